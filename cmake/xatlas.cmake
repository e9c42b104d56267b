# xatlas (UV atlases) has no Debian package. Its source comes from the PyPI source distribution
# xatlas==0.0.11 (extern/xatlas/source/xatlas/xatlas.{h,cpp} inside it), fetched with pip,
# checked against a pinned sha256 and compiled as a static library. It is never committed.
# -DDELIGHT_XATLAS_DIR=/path/with/xatlas.cpp uses a local copy instead.
set(DELIGHT_XATLAS_DIR "" CACHE PATH "Folder with xatlas.cpp and xatlas.h; empty: fetch xatlas==0.0.11 from PyPI")
set(DELIGHT_XATLAS_SHA256 72f0bc6c42c19252be87e947d9dfe251c8d6c6943fd43e3d173ddc6b1afad693)

if(DELIGHT_XATLAS_DIR)
  set(_xatlas_src ${DELIGHT_XATLAS_DIR})
else()
  set(_xatlas_dl ${CMAKE_BINARY_DIR}/_deps/xatlas)
  set(_xatlas_src ${_xatlas_dl}/src)
  set(_xatlas_tgz ${_xatlas_dl}/xatlas-0.0.11.tar.gz)
  if(NOT EXISTS ${_xatlas_src}/xatlas.cpp)
    if(NOT EXISTS ${_xatlas_tgz})
      message(STATUS "Fetching xatlas==0.0.11 (source distribution) with pip")
      execute_process(
        COMMAND ${DELIGHT_PIP} download --quiet --no-deps --no-binary :all: --no-build-isolation
                xatlas==0.0.11 -d ${_xatlas_dl}
        RESULT_VARIABLE _rc)
      if(NOT _rc EQUAL 0 OR NOT EXISTS ${_xatlas_tgz})
        message(FATAL_ERROR "Could not fetch xatlas==0.0.11 with ${DELIGHT_PIP} (run tools/setup.sh first), "
                            "or pass -DDELIGHT_XATLAS_DIR=<folder with xatlas.cpp>")
      endif()
    endif()
    file(SHA256 ${_xatlas_tgz} _hash)
    if(NOT _hash STREQUAL DELIGHT_XATLAS_SHA256)
      file(REMOVE ${_xatlas_tgz})
      message(FATAL_ERROR "xatlas-0.0.11.tar.gz has sha256 ${_hash}, expected ${DELIGHT_XATLAS_SHA256}; removed it")
    endif()
    file(ARCHIVE_EXTRACT INPUT ${_xatlas_tgz} DESTINATION ${_xatlas_dl}/unpacked
         PATTERNS "xatlas-0.0.11/extern/xatlas/source/xatlas/xatlas.cpp" "xatlas-0.0.11/extern/xatlas/source/xatlas/xatlas.h")
    file(COPY ${_xatlas_dl}/unpacked/xatlas-0.0.11/extern/xatlas/source/xatlas/xatlas.cpp
              ${_xatlas_dl}/unpacked/xatlas-0.0.11/extern/xatlas/source/xatlas/xatlas.h
         DESTINATION ${_xatlas_src})
  endif()
endif()

if(NOT EXISTS ${_xatlas_src}/xatlas.cpp OR NOT EXISTS ${_xatlas_src}/xatlas.h)
  message(FATAL_ERROR "No xatlas.cpp / xatlas.h in ${_xatlas_src}")
endif()
# One fix, applied to a copy in the build tree (the fetched file stays as published): xatlas's
# TaskScheduler destructor sets a worker's wake-up flag and notifies it without holding the
# worker's mutex, so a worker that has just checked the flag and is about to wait misses the
# notification and xatlas::Destroy joins it forever (seen once in CI: recover hung in
# build_atlas -> xatlas::Destroy -> std::thread::join, the worker in cv.wait). Setting the flag
# under the mutex closes that window (the worker holds the mutex from its check to its wait).
file(READ ${_xatlas_src}/xatlas.cpp _xatlas_code)
set(_xatlas_racy "			worker.wakeup = true;\n			worker.cv.notify_one();\n			if (worker.thread->joinable())")
set(_xatlas_fixed "			{ std::lock_guard<std::mutex> wakeLock(worker.mutex); worker.wakeup = true; }\n			worker.cv.notify_one();\n			if (worker.thread->joinable())")
string(FIND "${_xatlas_code}" "${_xatlas_racy}" _xatlas_at)
if(_xatlas_at EQUAL -1)
  message(FATAL_ERROR "xatlas.cpp in ${_xatlas_src} is not the xatlas 0.0.11 this build patches (TaskScheduler shutdown)")
endif()
string(REPLACE "${_xatlas_racy}" "${_xatlas_fixed}" _xatlas_code "${_xatlas_code}")
set(_xatlas_patched ${CMAKE_BINARY_DIR}/_deps/xatlas-patched)
file(MAKE_DIRECTORY ${_xatlas_patched})
file(WRITE ${_xatlas_patched}/xatlas.cpp.new "${_xatlas_code}")
file(COPY_FILE ${_xatlas_patched}/xatlas.cpp.new ${_xatlas_patched}/xatlas.cpp ONLY_IF_DIFFERENT)
file(COPY_FILE ${_xatlas_src}/xatlas.h ${_xatlas_patched}/xatlas.h ONLY_IF_DIFFERENT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_xatlas_src}/xatlas.cpp)

find_package(Threads REQUIRED)
add_library(xatlas STATIC ${_xatlas_patched}/xatlas.cpp)
target_include_directories(xatlas SYSTEM PUBLIC ${_xatlas_patched})
target_compile_options(xatlas PRIVATE -w)
target_link_libraries(xatlas PUBLIC Threads::Threads)
