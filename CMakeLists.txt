cmake_minimum_required(VERSION 3.16)
project(terrabox VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# The kernels target OpenCL 1.2 and the host uses nothing newer.
add_compile_definitions(CL_TARGET_OPENCL_VERSION=120)
find_package(OpenCL REQUIRED)
find_package(TIFF REQUIRED)
find_package(PNG REQUIRED)

# Kernels stay plain .cl files; at build time each is turned into a C array
# (its #include "x.h" lines inlined) so the binary runs from anywhere.
set(TB_KERNELS mipmap split scan raster raycast shade shadow ao microbench)
set(TB_KERNEL_HEADERS ${CMAKE_SOURCE_DIR}/kernels/common.h ${CMAKE_SOURCE_DIR}/kernels/raycast_step.h
                      ${CMAKE_SOURCE_DIR}/kernels/occlusion.h ${CMAKE_SOURCE_DIR}/kernels/lanes.h
                      ${CMAKE_SOURCE_DIR}/kernels/group_scan.h)
set(TB_KERNEL_C ${CMAKE_BINARY_DIR}/kernels_embedded.c)
set(TB_KERNEL_FILES "")
foreach(k ${TB_KERNELS})
  list(APPEND TB_KERNEL_FILES ${CMAKE_SOURCE_DIR}/kernels/${k}.cl)
endforeach()
# Commas, not semicolons: a list would split the custom command in the shell.
string(REPLACE ";" "," TB_KERNEL_NAMES "${TB_KERNELS}")
add_custom_command(
  OUTPUT ${TB_KERNEL_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${TB_KERNEL_C} -DKDIR=${CMAKE_SOURCE_DIR}/kernels
          -DNAMES=${TB_KERNEL_NAMES} -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${TB_KERNEL_FILES} ${TB_KERNEL_HEADERS} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernels")

# host/ by job: core (errors, arguments, the OpenCL context), data (loaders,
# mosaics, the pyramid file, image files), stages (the pipeline, each beside
# its kernels/*.cl), app (the command line, camera paths).
add_library(tbcore STATIC
  host/core/status.c host/core/args.c host/core/clctx.c host/core/cachedir.c host/core/kcache.c host/core/clock.c
  host/data/dem.c host/data/dem_tiff.c host/data/dem_hgt.c host/data/dem_png.c host/data/dem_procedural.c
  host/data/dem_mosaic.c host/data/dem_fill.c host/data/dem_scale.c host/data/pyramid.c host/data/georef.c
  host/data/image_io.c host/data/tiff_log.c host/data/heatmap.c host/data/ramp.c host/data/texture.c host/data/texture_georef.c
  host/data/sunpos.c
  host/stages/camera.c host/stages/terrain.c
  host/stages/scan.c host/stages/mipmap.c host/stages/split.c host/stages/raster.c host/stages/raycast.c
  host/stages/shade.c host/stages/shadow.c host/stages/ao.c host/stages/occlusion.c host/stages/tilepool.c host/stages/renderer.c
  host/app/path.c host/app/gpx.c host/app/flight.c host/app/y4m.c host/app/crossdev.c
  ${TB_KERNEL_C})
target_include_directories(tbcore PUBLIC ${CMAKE_SOURCE_DIR}/host/core ${CMAKE_SOURCE_DIR}/host/data
                           ${CMAKE_SOURCE_DIR}/host/stages ${CMAKE_SOURCE_DIR}/host/app)
# Threads: the procedural terrain is generated one band of rows per core.
find_package(Threads REQUIRED)
target_link_libraries(tbcore PUBLIC OpenCL::OpenCL TIFF::TIFF PNG::PNG Threads::Threads m)

# GDAL, where installed, reads every raster format the built-in loaders do
# not (host/data/dem_gdal.c); TERRABOX_GDAL=OFF builds without it even so.
option(TERRABOX_GDAL "Read other raster formats through GDAL when it is found" ON)
if(TERRABOX_GDAL)
  find_package(GDAL QUIET)
endif()
if(GDAL_FOUND)
  message(STATUS "GDAL ${GDAL_VERSION}: the GDAL loader is built")
  target_sources(tbcore PRIVATE host/data/dem_gdal.c)
  target_compile_definitions(tbcore PUBLIC TERRABOX_HAVE_GDAL=1)
  target_link_libraries(tbcore PUBLIC GDAL::GDAL)
else()
  message(STATUS "GDAL not found (or TERRABOX_GDAL=OFF): TIFF, PNG and SRTM .hgt only")
endif()

add_executable(terrabox host/app/main.c host/app/cli.c)
target_link_libraries(terrabox PRIVATE tbcore)
target_compile_definitions(terrabox PRIVATE TERRABOX_VERSION="${PROJECT_VERSION}")

option(TERRABOX_TESTS "Build the test suite" ON)
if(TERRABOX_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

add_subdirectory(bench)
