# Every test is its own process with a timeout. Exit status 77 = skipped.
set(TB_DATA_DEFAULT "${CMAKE_SOURCE_DIR}/../shared/data")

add_library(tbref STATIC reference.c)
target_link_libraries(tbref PUBLIC m)
add_library(tbtestlib STATIC testlib.c)
target_link_libraries(tbtestlib PUBLIC tbcore tbref)
target_compile_definitions(tbtestlib PRIVATE TB_DEFAULT_DATA_DIR="${TB_DATA_DEFAULT}")

function(tb_test name)
  cmake_parse_arguments(T "REF" "TIMEOUT" "" ${ARGN})
  add_executable(test-${name} test-${name}.c)
  target_link_libraries(test-${name} PRIVATE tbcore)
  if(T_REF)
    target_link_libraries(test-${name} PRIVATE tbtestlib)
  endif()
  target_compile_definitions(test-${name} PRIVATE TB_DEFAULT_DATA_DIR="${TB_DATA_DEFAULT}"
                             TB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND test-${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} SKIP_RETURN_CODE 77)
endfunction()

# Host-only tests (no OpenCL device needed).
tb_test(dem)
tb_test(mosaic)
tb_test(pyramid)
tb_test(tiff-window)
tb_test(path)
tb_test(geo)
tb_test(sunpos)
tb_test(fill)
tb_test(image-io)
tb_test(texture)
tb_test(reference REF)
if(GDAL_FOUND)
  tb_test(gdal)
endif()
# Kernel tests against the reference.
tb_test(kcache REF)
tb_test(lanes REF)
tb_test(mipmap REF)
tb_test(split REF)
tb_test(raster REF)
tb_test(raycast REF)
tb_test(shade REF)
tb_test(colour REF)
tb_test(shadow REF)
tb_test(ao REF)
tb_test(methods REF TIMEOUT 600)
tb_test(tiles REF TIMEOUT 600)
tb_test(stiff REF TIMEOUT 600)
tb_test(lod REF TIMEOUT 600)

# Intel's OpenCL runtime for CPUs (scripts/intel-opencl.sh, installed by
# scripts/install-deps.sh): a second implementation with its own compiler.
# Its ICD directory lists PoCL too; only the tests that use Intel's runtime
# get it, so that the others (Valgrind's above all) load PoCL alone.
if(DEFINED ENV{XDG_CACHE_HOME} AND NOT "$ENV{XDG_CACHE_HOME}" STREQUAL "")
  set(TB_VENDORS_DEFAULT "$ENV{XDG_CACHE_HOME}/terrabox/opencl-vendors")
else()
  set(TB_VENDORS_DEFAULT "$ENV{HOME}/.cache/terrabox/opencl-vendors")
endif()
set(TERRABOX_OPENCL_VENDORS "${TB_VENDORS_DEFAULT}" CACHE PATH
    "ICD directory naming PoCL and Intel's OpenCL runtime (scripts/intel-opencl.sh vendors)")
if(NOT EXISTS "${TERRABOX_OPENCL_VENDORS}")
  message(WARNING "${TERRABOX_OPENCL_VENDORS} not found: the *-intel and portability tests will fail "
                  "until scripts/install-deps.sh installs Intel's OpenCL runtime")
endif()
set(TB_INTEL_ENV "OCL_ICD_VENDORS=${TERRABOX_OPENCL_VENDORS}")

# Portability: every implementation and driver renders the same depth maps:
# PoCL pthread, PoCL basic and Intel's runtime, each of which must be there.
tb_test(portability REF)
set_tests_properties(portability PROPERTIES ENVIRONMENT
                     "POCL_DEVICES=pthread basic;${TB_INTEL_ENV};TB_REQUIRE_DEVICES=basic,Intel")
# The kernel tests once more on PoCL's `basic` driver (one thread per device)
# and on Intel's runtime.
foreach(t kcache lanes mipmap split raster raycast shade colour shadow ao methods stiff lod tiles)
  add_test(NAME ${t}-basic COMMAND test-${t})
  set_tests_properties(${t}-basic PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                       ENVIRONMENT "POCL_DEVICES=pthread basic;TERRABOX_DEVICE=basic")
  add_test(NAME ${t}-intel COMMAND test-${t})
  set_tests_properties(${t}-intel PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                       ENVIRONMENT "${TB_INTEL_ENV};TERRABOX_DEVICE=Intel")
endforeach()

# The command line: exit statuses, messages, no partial output.
add_executable(shadow-mask-check shadow-mask-check.c)
target_link_libraries(shadow-mask-check PRIVATE tbcore)
# In three parts of about equal time (test-cli.sh), which ctest runs side by side.
foreach(part 1 2 3)
  add_test(NAME cli-${part} COMMAND ${CMAKE_COMMAND} -E env TERRABOX=$<TARGET_FILE:terrabox>
           SHADOW_MASK_CHECK=$<TARGET_FILE:shadow-mask-check> TB_CLI_PART=${part}
           TB_TEST_DIR=${CMAKE_CURRENT_SOURCE_DIR} bash ${CMAKE_CURRENT_SOURCE_DIR}/test-cli.sh)
  set_tests_properties(cli-${part} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endforeach()
# A path's frames through the binary: --pipe's y4m against the PNGs, --resume.
tb_test(frames)
set_tests_properties(frames PROPERTIES ENVIRONMENT "TERRABOX=$<TARGET_FILE:terrabox>")

# Every kernel under Oclgrind's memory, uninitialised-value and data-race checks.
add_executable(oclgrind-scene oclgrind-scene.c)
target_link_libraries(oclgrind-scene PRIVATE tbtestlib)
target_compile_definitions(oclgrind-scene PRIVATE TB_DEFAULT_DATA_DIR="${TB_DATA_DEFAULT}")
add_executable(oclgrind-partial-write oclgrind/partial-write.c)
target_link_libraries(oclgrind-partial-write PRIVATE OpenCL::OpenCL)
add_test(NAME oclgrind COMMAND ${CMAKE_COMMAND} -E env SCENE=$<TARGET_FILE:oclgrind-scene>
         PARTIAL_WRITE=$<TARGET_FILE:oclgrind-partial-write>
         bash ${CMAKE_CURRENT_SOURCE_DIR}/test-oclgrind.sh)
set_tests_properties(oclgrind PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)

# The host side of a render under Valgrind (kernels compile under it: slow).
if(GDAL_FOUND)
  set(TB_VALGRIND_GDAL TB_TEST_GDAL=$<TARGET_FILE:test-gdal>)
endif()
add_test(NAME valgrind COMMAND ${CMAKE_COMMAND} -E env TERRABOX=$<TARGET_FILE:terrabox> ${TB_VALGRIND_GDAL}
         bash ${CMAKE_CURRENT_SOURCE_DIR}/test-valgrind.sh)
set_tests_properties(valgrind PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)

# Fuzz regression tests: each target of tests/fuzz/fuzz-load.c replays its
# stored findings and the seeds scripts/fuzz.sh fuzzes from (fuzz/seeds.list:
# the project's own and the shared data's); it fails on zero inputs and skips
# (77, after replaying the rest) where the shared data is missing.
set(TB_FUZZ_TARGETS tiff hgt png path pyramid gpx)
foreach(i RANGE 1 6)
  math(EXPR idx "${i} - 1")
  list(GET TB_FUZZ_TARGETS ${idx} name)
  add_executable(replay-${name} fuzz/fuzz-load.c fuzz/replay.c)
  target_link_libraries(replay-${name} PRIVATE tbcore)
  target_compile_definitions(replay-${name} PRIVATE TB_FUZZ_TARGET=${i}
                             TB_DEFAULT_DATA_DIR="${TB_DATA_DEFAULT}")
  add_test(NAME fuzz-${name} COMMAND replay-${name}
           --seeds ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds.list ${CMAKE_SOURCE_DIR}
           ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name})
  set_tests_properties(fuzz-${name} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()

# Sanitizer builds: LeakSanitizer's suppressions, one allocation site outside
# terrabox each (tests/lsan.supp says why each is there).
if(CMAKE_C_FLAGS MATCHES "sanitize=address")
  get_property(tb_all_tests DIRECTORY PROPERTY TESTS)
  set_property(TEST ${tb_all_tests} APPEND PROPERTY ENVIRONMENT
               "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
endif()

# bench/tb-bigdem's output against its terrain (bench/bigdem.h), read back
# through tb_dem_load and the TIFF window reader.
add_executable(test-bigdem test-bigdem.c)
target_link_libraries(test-bigdem PRIVATE tbcore)
target_compile_definitions(test-bigdem PRIVATE TB_DEFAULT_DATA_DIR="${TB_DATA_DEFAULT}")
add_test(NAME bigdem COMMAND test-bigdem $<TARGET_FILE:tb-bigdem>)
set_tests_properties(bigdem PROPERTIES TIMEOUT 120)

# bench/tb-micro once, on the procedural terrain: every benchmark runs and
# checks its own result (the mipmap against the host, the split census
# against the loop, the rasterizer's cover, the floor's depth against B's),
# so that a change to a stage's kernel arguments cannot leave it broken
# until the next run-all.
add_test(NAME micro COMMAND tb-micro --runs 1)
set_tests_properties(micro PROPERTIES TIMEOUT 300)

# bench/results_splice.py, which copies run-all's tables into
# bench/RESULTS.md: its blocks on a small page, its errors, and the committed
# page against the committed log.
add_test(NAME results-splice COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test-results-splice.sh)
set_tests_properties(results-splice PROPERTIES TIMEOUT 60)

# bench/'s other C tools (tb-table1, tb-fig8, tb-pareto, tb-steps) and
# bench/instr.sh once each on a small image of the benchmark DEM: each
# finishes and writes what it promises.
add_test(NAME bench-tools COMMAND ${CMAKE_COMMAND} -E env TABLE1=$<TARGET_FILE:tb-table1>
         FIG8=$<TARGET_FILE:tb-fig8> PARETO=$<TARGET_FILE:tb-pareto> STEPS=$<TARGET_FILE:tb-steps>
         TB_BUILD=$<TARGET_FILE_DIR:terrabox>
         TB_DEFAULT_DATA=${TB_DATA_DEFAULT}
         bash ${CMAKE_CURRENT_SOURCE_DIR}/test-bench-tools.sh)
# 600 s: bench/instr.sh runs a frame under callgrind, where PoCL compiles
# every kernel for the CPU valgrind reports; with an empty kernel cache (a
# fresh CI machine) that alone took 346 s on the Sapphire Rapids Xeon, and
# the test timed out at 300 s there, beside the valgrind test.
set_tests_properties(bench-tools PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
