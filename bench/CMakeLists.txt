# The benchmarks of bench/RESULTS.md: tb-micro, one microbenchmark per kernel
# stage (micro.c; bench/compare compares two of its JSON files), and the
# paper's Table 1, Fig. 8 and error against run time (table1.c, fig8.c,
# pareto.c on benchlib.c). bench/run-all.sh runs them all.

# The commit is recorded at configure time; TB_COMMIT in the environment
# overrides it at run time (a build configured before the last commit, or a
# tree outside git).
set(TB_COMMIT_CONFIGURED "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short HEAD
                  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE tb_git_head OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE tb_git_rc ERROR_QUIET)
  if(tb_git_rc EQUAL 0 AND tb_git_head)
    set(TB_COMMIT_CONFIGURED "${tb_git_head}")
    # Re-configure when HEAD moves (a checkout changes HEAD, a commit the
    # branch's ref), so the recorded commit does not go stale.
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path HEAD --symbolic-full-name HEAD
                    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                    OUTPUT_VARIABLE tb_git_paths OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    string(REPLACE "\n" ";" tb_git_paths "${tb_git_paths}")
    list(GET tb_git_paths 0 tb_git_head_file)
    set(tb_git_watch ${tb_git_head_file})
    list(LENGTH tb_git_paths tb_n)
    if(tb_n GREATER 1)
      list(GET tb_git_paths 1 tb_ref)
      execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --git-path ${tb_ref}
                      WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                      OUTPUT_VARIABLE tb_ref_file OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      list(APPEND tb_git_watch ${tb_ref_file})
    endif()
    foreach(f ${tb_git_watch})
      if(NOT IS_ABSOLUTE "${f}")
        set(f "${CMAKE_SOURCE_DIR}/${f}")
      endif()
      if(EXISTS "${f}")
        set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${f}")
      endif()
    endforeach()
  endif()
endif()

# bench/views.txt, the paper's views, compiled in for views.c to parse
# (bench/views.sh reads the same file); regenerated when it changes.
set(TB_VIEWS_C ${CMAKE_CURRENT_BINARY_DIR}/views_embedded.c)
add_custom_command(
  OUTPUT ${TB_VIEWS_C}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/views.txt -DOUT=${TB_VIEWS_C} -DSYMBOL=bl_views_text
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/views.txt ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding bench/views.txt")
add_library(tbviews STATIC views.c ${TB_VIEWS_C})
target_include_directories(tbviews PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tbviews PUBLIC tbcore)

add_executable(tb-micro micro.c)
target_link_libraries(tb-micro PRIVATE tbviews)
target_compile_definitions(tb-micro PRIVATE TB_COMMIT_CONFIGURED="${TB_COMMIT_CONFIGURED}"
                           TB_DEFAULT_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")

add_library(tbbench STATIC benchlib.c)
target_link_libraries(tbbench PUBLIC tbviews)
target_compile_definitions(tbbench PRIVATE TB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
foreach(b table1 fig8 pareto depthcmp steps height)
  add_executable(tb-${b} ${b}.c)
  target_link_libraries(tb-${b} PRIVATE tbbench)
endforeach()

# tb-embree (embree.c): Embree 3 on the same terrain and rays, a CPU peer to
# compare with. Only where Embree 3 is installed (Debian: libembree-dev, in
# scripts/install-bench-deps.sh), so terrabox and its tests never need it.
find_package(embree 3 QUIET)
find_package(Threads)
if(embree_FOUND AND Threads_FOUND)
  add_executable(tb-embree embree.c)
  target_link_libraries(tb-embree PRIVATE tbbench embree Threads::Threads)
  target_compile_definitions(tb-embree PRIVATE TB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  message(STATUS "Embree ${embree_VERSION} found: building bench/tb-embree")
else()
  message(STATUS "Embree 3 not found: bench/tb-embree is not built (scripts/install-bench-deps.sh installs libembree-dev)")
endif()

# tb-bigdem (tb-bigdem.c): an N x N int16 GeoTIFF of the terrain of
# bigdem.h, written tile by tile, for pyramid builds of DEMs larger than
# memory (bench/pyramid.sh, issue 12). Host only: tbcore for libtiff.
add_executable(tb-bigdem tb-bigdem.c)
target_link_libraries(tb-bigdem PRIVATE tbcore)
