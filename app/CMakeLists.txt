# app/: what both binaries share above the libraries: exit statuses and the version. Header-only.
inclino_library(inclino_app)
target_compile_definitions(inclino_app INTERFACE INCLINO_VERSION="${PROJECT_VERSION}")
