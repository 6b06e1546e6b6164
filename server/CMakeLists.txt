# agad: the HTTP daemon (cpp-httplib), SQLite store, queue and workers.
find_package(ZLIB REQUIRED)
file(GLOB AGA_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(AGA_SERVER_SOURCES)
  add_library(aga_server ${AGA_SERVER_SOURCES})
  add_library(aga::server ALIAS aga_server)
  target_include_directories(aga_server PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(aga_server PUBLIC aga::api
    PRIVATE SQLite::SQLite3 PkgConfig::LIBPQ PkgConfig::HTTPLIB ZLIB::ZLIB Threads::Threads aga_warnings)
  add_executable(agad ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  target_link_libraries(agad PRIVATE aga::server Threads::Threads aga_warnings)
endif()
