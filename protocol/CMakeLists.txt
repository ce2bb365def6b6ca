# protocol/: pure codecs (frames, E2E, SDO, object dictionary and register tables). No sockets, no clock.
file(GLOB INCLINO_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(inclino_protocol STATIC ${INCLINO_PROTOCOL_SOURCES})
target_include_directories(inclino_protocol PUBLIC ${INCLINO_ROOT})
target_link_libraries(inclino_protocol PUBLIC inclino_calib ZLIB::ZLIB)
# 0x100A (software version) is the project's version.
target_compile_definitions(inclino_protocol PRIVATE INCLINO_VERSION="${PROJECT_VERSION}")
