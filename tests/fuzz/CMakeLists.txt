# libFuzzer targets (DEHP_FUZZ=ON, clang; run by tools/fuzz.sh):
#   fuzz_transitions  bytes -> TransitionBatch -> ValidateBatch -> buffer
#   fuzz_files        checkpoint envelope, policy and learner checkpoint
#                     payloads, demo HDF5 files
#   fuzz_make_seeds   writes the seed corpus committed under corpus/
foreach(t transitions files)
  add_executable(fuzz_${t} ${t}_fuzz.cc)
  target_compile_options(fuzz_${t} PRIVATE ${DEHP_WARNINGS})
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_transitions PRIVATE dehp_learner_service)
target_link_libraries(fuzz_files PRIVATE dehp_learner dehp_dataset)
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE dehp_learner dehp_dataset)
