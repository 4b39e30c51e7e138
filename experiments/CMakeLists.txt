# The `hairlab` executable: main.cc plus one cmd_<name>.cc per subcommand
# (each registers itself; adding a command is adding its file).
file(GLOB HAIRLAB_COMMAND_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc")
add_executable(hairlab main.cc command.cc ${HAIRLAB_COMMAND_SOURCES})
hairlab_apply_common(hairlab)
target_link_libraries(hairlab PRIVATE hairlab_core hairlab_sim hairlab_recon hairlab_calib hairlab_eval CLI11::CLI11)
set_target_properties(hairlab PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
