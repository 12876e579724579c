# libFuzzer targets: one input → one call of the product's entry point; any crash, sanitizer report
# or uncaught exception is a finding. Run by scripts/fuzz.sh with the seed corpus in corpus/<target>.
function(cdpr_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

cdpr_fuzzer(fuzz_job_document cdpr_job)
cdpr_fuzzer(fuzz_simulate cdpr_job)
cdpr_fuzzer(fuzz_checkpoint cdpr_job)
cdpr_fuzzer(fuzz_http cdpr_server)
