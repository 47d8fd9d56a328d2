file(GLOB ODESTUDY_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(odestudy ${ODESTUDY_APP_SOURCES})
target_compile_options(odestudy PRIVATE ${ODESTUDY_WARNINGS})
target_link_libraries(odestudy PRIVATE odestudy::core fmt::fmt nlohmann_json::nlohmann_json CLI11::CLI11)
# `odestudy report` renders with the plotting script of this source tree.
target_compile_definitions(odestudy PRIVATE ODESTUDY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
