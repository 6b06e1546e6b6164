# aga_api: the job model (JSON <-> settings, validation, runners, result documents).
file(GLOB_RECURSE AGA_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(aga_api ${AGA_API_SOURCES})
add_library(aga::api ALIAS aga_api)
target_include_directories(aga_api PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(aga_api PUBLIC aga::core aga::ephemeris nlohmann_json::nlohmann_json
  PRIVATE Threads::Threads aga_warnings)
