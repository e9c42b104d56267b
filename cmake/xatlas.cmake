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
find_package(Threads REQUIRED)
add_library(xatlas STATIC ${_xatlas_src}/xatlas.cpp)
target_include_directories(xatlas SYSTEM PUBLIC ${_xatlas_src})
target_compile_options(xatlas PRIVATE -w)
target_link_libraries(xatlas PUBLIC Threads::Threads)
