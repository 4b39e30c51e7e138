# libFuzzer harnesses over every reader of untrusted input (HAIRLAB_FUZZ=ON,
# clang only; `make fuzz` configures build-fuzz/ and runs scripts/fuzz.sh).
# The libraries are instrumented too (hairlab_apply_common adds
# -fsanitize=fuzzer-no-link,address,undefined), so coverage guides the fuzzer
# through the readers, not only through the harness.
add_library(hairlab_fuzz_input STATIC fuzz_input.cc)
hairlab_apply_common(hairlab_fuzz_input)

# hairlab_add_fuzzer(NAME hair_ply SOURCE hair_fuzzer.cc LIBS hairlab_core [EXTENSION .ply])
function(hairlab_add_fuzzer)
  cmake_parse_arguments(ARG "" "NAME;SOURCE;EXTENSION" "LIBS" ${ARGN})
  set(exe fuzz_${ARG_NAME})
  add_executable(${exe} ${ARG_SOURCE})
  hairlab_apply_common(${exe})
  target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${exe} PRIVATE hairlab_fuzz_input ${ARG_LIBS})
  if(ARG_EXTENSION)
    target_compile_definitions(${exe} PRIVATE HAIRLAB_FUZZ_EXTENSION="${ARG_EXTENSION}")
  endif()
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/fuzz")
  set_property(GLOBAL APPEND PROPERTY HAIRLAB_FUZZERS ${exe})
endfunction()

foreach(ext hair data ply bin tfx)
  hairlab_add_fuzzer(NAME hair${ext} SOURCE hair_fuzzer.cc EXTENSION .${ext} LIBS hairlab_core)
endforeach()
foreach(ext obj ply)
  hairlab_add_fuzzer(NAME mesh${ext} SOURCE mesh_fuzzer.cc EXTENSION .${ext} LIBS hairlab_sim)
endforeach()
hairlab_add_fuzzer(NAME capture SOURCE capture_fuzzer.cc LIBS hairlab_core)
hairlab_add_fuzzer(NAME scene SOURCE scene_fuzzer.cc LIBS hairlab_sim)
hairlab_add_fuzzer(NAME study SOURCE study_fuzzer.cc LIBS hairlab_eval)
hairlab_add_fuzzer(NAME options SOURCE options_fuzzer.cc LIBS hairlab_eval hairlab_sim)

# The seed writer is a plain program (its own main), linked with the
# sanitizers' runtime only, and with core alone so that the strand harnesses
# can start before the other libraries are built.
add_executable(fuzz_make_seeds make_seeds.cc)
hairlab_apply_common(fuzz_make_seeds)
target_link_libraries(fuzz_make_seeds PRIVATE hairlab_core)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/fuzz")

get_property(fuzzers GLOBAL PROPERTY HAIRLAB_FUZZERS)
add_custom_target(fuzzers DEPENDS ${fuzzers} fuzz_make_seeds)
