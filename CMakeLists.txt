cmake_minimum_required(VERSION 3.22)
project(delight VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(DELIGHT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DELIGHT_BUILD_TESTS "Build the tests" ON)
# delight is built from source on the machine that runs it: its own vector code (Sobol points,
# light samples, hit reading) then uses that CPU's instructions (AVX2 and FMA where there are).
# Embree picks its kernels at run time either way. bench_irradiance on the 2-core EPYC VM: E_d
# 0.60 → 0.64 of plain Embree. OFF gives a binary for any x86-64 (results differ in the last bits:
# FMA contraction), e.g. to copy it to another machine.
option(DELIGHT_NATIVE "Compile for the build machine's CPU (-march=native)" ON)

add_compile_options(-Wall -Wextra)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # Eight-lane vectors passed by value without AVX: GCC notes that the ABI would differ from an
  # AVX build; every translation unit here is compiled with the same flags.
  add_compile_options(-Wno-psabi)
endif()
if(DELIGHT_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native DELIGHT_HAS_MARCH_NATIVE)
  if(DELIGHT_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()
if(DELIGHT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(pugixml REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(assimp REQUIRED)
find_package(ZLIB REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 QUIET)
find_package(OpenCV REQUIRED COMPONENTS core imgproc photo imgcodecs)

set(DELIGHT_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python with mitsuba and numpy (tools/setup.sh)")
set(DELIGHT_PIP "${PROJECT_SOURCE_DIR}/.venv/bin/pip" CACHE FILEPATH "pip used to fetch xatlas's source")
include(cmake/xatlas.cmake)

# One library per module; a module links only the modules to its left (DESIGN.md).
function(delight_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(delight_${name} STATIC ${M_SOURCES})
  target_include_directories(delight_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(delight_${name} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
endfunction()

delight_module(core SOURCES src/core/math.cpp src/core/error.cpp src/core/log.cpp src/core/parallel.cpp src/core/progress.cpp
               PUBLIC fmt::fmt spdlog::spdlog TBB::tbb)
delight_module(image SOURCES src/image/image.cpp src/image/filters.cpp PUBLIC delight_core PRIVATE OpenImageIO::OpenImageIO ${OpenCV_LIBS})
target_include_directories(delight_image SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
delight_module(scene SOURCES src/scene/camera.cpp src/scene/texture.cpp src/scene/lights.cpp
               # parser, builder, shapes, mesh files:
               src/scene/scene.cpp src/scene/xml.cpp src/scene/builder.cpp src/scene/shapes.cpp src/scene/mesh_io.cpp src/scene/spectrum.cpp
               src/scene/serialized.cpp
               PUBLIC delight_image PRIVATE pugixml::pugixml tinyobjloader::tinyobjloader assimp::assimp ZLIB::ZLIB)
delight_module(trace SOURCES src/trace/tracer.cpp PUBLIC delight_scene PRIVATE embree)
delight_module(atlas SOURCES src/atlas/atlas.cpp src/atlas/texel_map.cpp PUBLIC delight_scene PRIVATE xatlas)
delight_module(bake SOURCES src/bake/captures.cpp src/bake/bake.cpp PUBLIC delight_atlas delight_trace)
delight_module(solve SOURCES src/solve/solve.cpp PUBLIC delight_light delight_bake)
delight_module(export SOURCES src/export/obj.cpp src/export/mitsuba_xml.cpp PUBLIC delight_atlas)
delight_module(light SOURCES src/light/emitter_sampler.cpp src/light/light_tracer.cpp src/light/photon_emitter.cpp src/light/direct.cpp src/light/gather.cpp src/light/smooth.cpp PUBLIC delight_atlas delight_trace)
# The light samplers' scalar and vector paths are the same float operations in the same order
# (tests compare their lanes bit for bit); without contraction the compiler cannot fuse a
# multiply-add in one path and not the other (it did in the sanitizer build: 20-50 ULPs).
set_source_files_properties(src/light/emitter_sampler.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
find_package(nlohmann_json REQUIRED)
delight_module(report SOURCES src/report/report.cpp src/report/picture.cpp src/report/svg.cpp
               PUBLIC delight_image PRIVATE delight_export nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(delight_report SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
delight_module(pipeline SOURCES src/pipeline/recover.cpp PUBLIC delight_solve delight_export PRIVATE delight_report nlohmann_json::nlohmann_json)
delight_module(render SOURCES src/render/render.cpp PUBLIC delight_light)
delight_module(eval SOURCES src/eval/stats.cpp src/eval/albedo.cpp src/eval/images.cpp src/eval/evaluate.cpp
               PUBLIC delight_render delight_bake delight_export PRIVATE nlohmann_json::nlohmann_json)

add_executable(delight apps/delight/main.cpp)
target_link_libraries(delight PRIVATE delight_render delight_pipeline delight_eval delight_report)
target_compile_definitions(delight PRIVATE DELIGHT_VERSION="${PROJECT_VERSION}")
if(TARGET CLI11::CLI11)
  target_link_libraries(delight PRIVATE CLI11::CLI11)
endif()

add_subdirectory(bench)

if(DELIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
