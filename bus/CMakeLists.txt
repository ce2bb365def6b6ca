# bus/: the small CAN interface (send, receive with timeout), SocketCAN and in-memory implementations.
file(GLOB INCLINO_BUS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(inclino_bus STATIC ${INCLINO_BUS_SOURCES})
target_include_directories(inclino_bus PUBLIC ${INCLINO_ROOT})
target_link_libraries(inclino_bus PUBLIC inclino_protocol)
