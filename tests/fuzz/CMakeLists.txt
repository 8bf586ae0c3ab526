# the harnesses in build/tests/fuzz/ (scripts/fuzz.sh runs them from there)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# Fuzz harnesses over every byte string the server and the model loader accept. With
# EVB_FUZZ=ON (clang; scripts/fuzz.sh) each is a libFuzzer binary <name>; otherwise a replay
# driver <name>_replay runs the committed corpus and seeded mutations of it as a ctest case.
# evb_add_fuzz(name source corpus_subdir libs...)
function(evb_add_fuzz name source corpus)
  if(EVB_FUZZ)
    add_executable(${name} ${source})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    set(name ${name}_replay)
    add_executable(${name} ${source} replay_main.cc)
    add_test(NAME ${name} COMMAND ${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${corpus} --mutations 100)
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  evb_set_warnings(${name})
endfunction()

evb_add_fuzz(request_fuzz request_fuzz.cc request evb::server evb::protocol)
evb_add_fuzz(model_file_fuzz model_file_fuzz.cc model_file evb::core evb::io)

# the seed corpus generator (run by hand; its output is committed)
add_executable(make_seed_corpus make_seed_corpus.cc)
target_link_libraries(make_seed_corpus PRIVATE evb::core evb::io evb::lcmtypes)
target_include_directories(make_seed_corpus PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(make_seed_corpus PRIVATE EVB_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
evb_set_warnings(make_seed_corpus)
