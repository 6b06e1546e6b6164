# The viewer: static files copied into ${PROJECT_BINARY_DIR}/viewer at every build, with plotly.js
# from web/node_modules (installed by `npm ci` in scripts/setup.sh; nothing third-party is
# committed). Without node_modules the page files are copied alone and agad's / says the
# viewer is not built.
add_custom_target(aga_web ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DDST=${PROJECT_BINARY_DIR}/viewer
          -P ${CMAKE_CURRENT_SOURCE_DIR}/copy_web.cmake
  COMMENT "viewer: copying web/ into the build tree"
  VERBATIM)
