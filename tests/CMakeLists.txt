find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: every tests/unit/*.cpp in one executable.
file(GLOB DELIGHT_UNIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(delight_unit ${DELIGHT_UNIT_SOURCES})
target_link_libraries(delight_unit PRIVATE delight_render delight_pipeline delight_eval delight_report GTest::gtest GTest::gtest_main)
# Modules' internal headers (src/<module>/*.h), for tests of their parts.
target_include_directories(delight_unit PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(delight_unit PRIVATE
  DELIGHT_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  DELIGHT_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
gtest_discover_tests(delight_unit DISCOVERY_TIMEOUT 60)

# Command-line and conformance tests are Python scripts run with the project's venv.
file(GLOB DELIGHT_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/test_*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/conformance/test_*.py)
foreach(script ${DELIGHT_PY_TESTS})
  get_filename_component(dir ${script} DIRECTORY)
  get_filename_component(group ${dir} NAME)
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME ${group}.${name} COMMAND ${DELIGHT_PYTHON} ${script})
  set_tests_properties(${group}.${name} PROPERTIES
    ENVIRONMENT "DELIGHT_BIN=$<TARGET_FILE:delight>;DELIGHT_SHARED_DATA=${PROJECT_SOURCE_DIR}/../shared/data;DELIGHT_WORK=${CMAKE_CURRENT_BINARY_DIR}/work"
    SKIP_RETURN_CODE 77 TIMEOUT 1200)
endforeach()

# The accuracy gate (issue 4): a reduced accuracy benchmark (bench/accuracy/run.py --gate) whose
# albedo, re-render and region errors must stay under bench/accuracy/ci_thresholds.json (measured
# values plus a margin from their spread over seeds). Skips (77) when datasets/*/views are missing.
add_test(NAME accuracy.quick
  COMMAND ${DELIGHT_PYTHON} ${PROJECT_SOURCE_DIR}/bench/accuracy/run.py
          --gate ${PROJECT_SOURCE_DIR}/bench/accuracy/ci_thresholds.json --delight $<TARGET_FILE:delight>
          --out ${CMAKE_CURRENT_BINARY_DIR}/work/accuracy-quick
          --results ${CMAKE_CURRENT_BINARY_DIR}/work/accuracy-quick/result)
set_tests_properties(accuracy.quick PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS accuracy)
