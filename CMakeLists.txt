cmake_minimum_required(VERSION 3.18)
project(tlbf VERSION 0.1 LANGUAGES C CXX)

# One build: a static library per module, the `tlbf` program, tests (cmocka
# under ctest) and benchmarks. Dependencies are Debian 12 packages only;
# scripts/run.sh installs them.

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TLBF_WERROR "Treat warnings as errors (on in CI)" OFF)
option(TLBF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TLBF_FUZZ "Build libFuzzer targets (needs clang)" OFF)

set(TLBF_WARNINGS -Wall -Wextra)
set(TLBF_C_WARNINGS ${TLBF_WARNINGS} -Wpedantic)
if(TLBF_WERROR)
  list(APPEND TLBF_WARNINGS -Werror)
  list(APPEND TLBF_C_WARNINGS -Werror)
endif()
if(TLBF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(TLBF_FUZZ)
  # coverage instrumentation for the libraries too, so libFuzzer sees their edges
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(PkgConfig REQUIRED)
find_package(Simbody 3.7 CONFIG REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(LIBXML2 REQUIRED IMPORTED_TARGET libxml-2.0)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

function(tlbf_c_target t)
  target_compile_options(${t} PRIVATE $<$<COMPILE_LANGUAGE:C>:${TLBF_C_WARNINGS}>
                                      $<$<COMPILE_LANGUAGE:CXX>:${TLBF_WARNINGS}>)
endfunction()

# --- core/base: errors, notes, functions, small helpers (every module links it)
add_library(tlbf_base STATIC core/base/base.c core/base/function.c)
target_include_directories(tlbf_base PUBLIC core/base)
# GSL without its reference CBLAS (gsl.pc adds -lgslcblas): OpenBLAS provides
# cblas_*, and libgslcblas first in the load order would shadow it.
find_library(TLBF_GSL_LIBRARY gsl REQUIRED)
target_include_directories(tlbf_base PUBLIC ${GSL_INCLUDE_DIRS})
target_link_libraries(tlbf_base PUBLIC ${TLBF_GSL_LIBRARY} PkgConfig::OPENBLAS m)
tlbf_c_target(tlbf_base)

# --- simbody_bridge: C++17 behind a C header
file(GLOB TLBF_BRIDGE_SOURCES CONFIGURE_DEPENDS simbody_bridge/*.cpp)
add_library(tlbf_simbody STATIC ${TLBF_BRIDGE_SOURCES})
target_include_directories(tlbf_simbody PUBLIC simbody_bridge)
target_link_libraries(tlbf_simbody PUBLIC tlbf_base PRIVATE SimTKsimbody SimTKmath SimTKcommon)
tlbf_c_target(tlbf_simbody)
# Simbody's own headers are not warning-clean.
target_compile_options(tlbf_simbody PRIVATE -Wno-unused-parameter -Wno-deprecated-copy)

# --- muscles and meshes (C, no Simbody)
set(TLBF_OPTIONAL_MODULES)
foreach(mod muscles meshes)
  file(GLOB _src CONFIGURE_DEPENDS ${mod}/*.c)
  if(_src)
    add_library(tlbf_${mod} STATIC ${_src})
    target_include_directories(tlbf_${mod} PUBLIC ${mod})
    target_link_libraries(tlbf_${mod} PUBLIC tlbf_base)
    tlbf_c_target(tlbf_${mod})
    list(APPEND TLBF_OPTIONAL_MODULES tlbf_${mod})
  endif()
endforeach()
if(TARGET tlbf_meshes)
  # assimp for the formats it reads; libxml2 and zlib for OpenSim's .vtp
  find_package(ZLIB REQUIRED)
  target_link_libraries(tlbf_meshes PUBLIC PkgConfig::ASSIMP PRIVATE PkgConfig::LIBXML2 ZLIB::ZLIB
    PkgConfig::JANSSON) # landmark files
endif()

# --- core submodules: one folder, one public header, one static library each.
# The arrows point one way (docs/architecture.md):
#   model, io, qp -> base;  dynamics -> model, io, simbody;  control -> dynamics
function(tlbf_core_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS core/${name}/*.c)
  add_library(tlbf_${name} STATIC ${_src})
  target_include_directories(tlbf_${name} PUBLIC core/${name})
  target_link_libraries(tlbf_${name} PUBLIC tlbf_base ${M_DEPS})
  tlbf_c_target(tlbf_${name})
endfunction()
tlbf_core_module(model DEPS PkgConfig::JANSSON PkgConfig::LIBXML2)
tlbf_core_module(io DEPS PkgConfig::PLPLOT)
tlbf_core_module(bones DEPS tlbf_model tlbf_meshes) # a model's bone meshes (docs/meshes.md)
tlbf_core_module(qp DEPS PkgConfig::IPOPT PkgConfig::LAPACKE PkgConfig::OPENBLAS PkgConfig::JANSSON ${CMAKE_DL_LIBS})
tlbf_core_module(dynamics DEPS tlbf_model tlbf_io tlbf_simbody ${TLBF_OPTIONAL_MODULES}
  PkgConfig::LAPACKE PkgConfig::OPENBLAS PkgConfig::GSL)
tlbf_core_module(analysis DEPS tlbf_dynamics tlbf_qp tlbf_io PkgConfig::JANSSON
  PkgConfig::LAPACKE PkgConfig::OPENBLAS)
# sweeps (core/analysis/sweep*.c): threads always, MPI ranks when Open MPI is installed
find_package(Threads REQUIRED)
find_package(MPI COMPONENTS C)
target_link_libraries(tlbf_analysis PUBLIC Threads::Threads)
if(MPI_C_FOUND)
  target_link_libraries(tlbf_analysis PRIVATE MPI::MPI_C)
  target_compile_definitions(tlbf_analysis PRIVATE TLBF_HAVE_MPI=1)
else()
  message(STATUS "MPI not found (libopenmpi-dev): sweeps run on threads only")
endif()
tlbf_core_module(control DEPS tlbf_analysis tlbf_dynamics tlbf_io PkgConfig::JANSSON
  PkgConfig::LAPACKE PkgConfig::OPENBLAS)

# views: scenes exported by assimp, rendered offscreen by Mesa (OSMesa), PNG by libpng
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)
tlbf_core_module(views DEPS tlbf_dynamics tlbf_bones tlbf_io ${TLBF_OPTIONAL_MODULES} PkgConfig::ASSIMP
  PkgConfig::JANSSON PkgConfig::OSMESA PkgConfig::LIBPNG)

# tlbf_core: everything of core/, for the program, tests and benchmarks.
add_library(tlbf_core INTERFACE)
target_link_libraries(tlbf_core INTERFACE tlbf_views tlbf_control tlbf_analysis tlbf_dynamics tlbf_qp
  tlbf_io tlbf_bones tlbf_model tlbf_simbody tlbf_base)

# --- what every benchmark measures and records (benchmarks/common, docs/benchmarks.md)
add_library(tlbf_benchkit STATIC benchmarks/common/benchkit.c)
target_include_directories(tlbf_benchkit PUBLIC benchmarks/common)
target_link_libraries(tlbf_benchkit PUBLIC tlbf_base PkgConfig::JANSSON)
target_compile_definitions(tlbf_benchkit PRIVATE TLBF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  TLBF_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
tlbf_c_target(tlbf_benchkit)

# --- MuJoCo (Debian libmujoco-dev 2.2): the outside reference for sphere and
# cylinder paths (benchmarks/paths/mujoco_rig.c, used by test_mujoco_paths and
# bench_paths). Optional: without it test_mujoco_paths is not built and
# bench_paths leaves out the MuJoCo cases.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(MUJOCO_LIBRARY mujoco)
if(MUJOCO_INCLUDE_DIR AND MUJOCO_LIBRARY)
  set(TLBF_HAVE_MUJOCO ON)
  add_library(tlbf_mujoco_rig STATIC benchmarks/paths/mujoco_rig.c)
  target_include_directories(tlbf_mujoco_rig PUBLIC benchmarks/paths ${MUJOCO_INCLUDE_DIR})
  target_link_libraries(tlbf_mujoco_rig PUBLIC tlbf_base ${MUJOCO_LIBRARY} m)
  tlbf_c_target(tlbf_mujoco_rig)
else()
  set(TLBF_HAVE_MUJOCO OFF)
  message(STATUS "MuJoCo not found (libmujoco-dev): no test_mujoco_paths, bench_paths without MuJoCo")
endif()

# --- the QP benchmark runner and instance generator (benchmarks/qp), used by
# `tlbf qpbench`, `tlbf demo` and build/bench_qp.
add_library(tlbf_qpbench STATIC benchmarks/qp/qp_bench.c)
target_include_directories(tlbf_qpbench PUBLIC benchmarks/qp)
target_link_libraries(tlbf_qpbench PUBLIC tlbf_qp tlbf_io tlbf_benchkit)
tlbf_c_target(tlbf_qpbench)

# --- the tlbf program
file(GLOB TLBF_CLI_SOURCES CONFIGURE_DEPENDS cli/*.c)
add_executable(tlbf ${TLBF_CLI_SOURCES})
target_link_libraries(tlbf PRIVATE tlbf_core tlbf_qpbench)
tlbf_c_target(tlbf)
target_compile_definitions(tlbf PRIVATE TLBF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# --- tests: every tests/test_*.c (or .cpp) is one cmocka executable under ctest.
# A program whose main is tlbf_test_main (tests/tlbf_test_util.h) has two
# groups: <name> runs the data-free tests, which must pass everywhere, and
# <name>_reference (label `reference`) the tests that need the OpenSim
# reference data. Exit status 77 means "skipped for lack of that data", and
# ctest reports it as Skipped, not Passed. TLBF_REFERENCE_DATA in the
# environment of ctest overrides the folder configured here;
# TLBF_REQUIRE_REFERENCE_DATA=1 turns such skips into failures (CI).
enable_testing()
if(DEFINED ENV{TLBF_REFERENCE_DATA})
  set(TLBF_REFERENCE_DATA_DEFAULT "$ENV{TLBF_REFERENCE_DATA}")
else()
  get_filename_component(TLBF_REFERENCE_DATA_DEFAULT "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" ABSOLUTE)
endif()
set(TLBF_REFERENCE_DATA "${TLBF_REFERENCE_DATA_DEFAULT}" CACHE PATH "OpenSim reference data (../shared/data)")
file(GLOB TLBF_TEST_SOURCES CONFIGURE_DEPENDS tests/test_*.c tests/test_*.cpp)
foreach(src ${TLBF_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(name STREQUAL "test_mujoco_paths" AND NOT TLBF_HAVE_MUJOCO)
    continue()
  endif()
  add_executable(${name} ${src} tests/tlbf_test_util.c)
  if(name STREQUAL "test_qp")
    target_sources(${name} PRIVATE tests/qp_random.c) # the random QPs (tests/qp_random.h)
  endif()
  if(name STREQUAL "test_meshes")
    target_link_libraries(${name} PRIVATE tlbf_meshes ZLIB::ZLIB) # writes compressed .vtp
  endif()
  if(name MATCHES "^test_(muscle_system|effort)$")
    target_sources(${name} PRIVATE tests/tlbf_test_muscles.c) # tests/tlbf_test_muscles.h
  endif()
  if(name MATCHES "^test_(posture|reach)$")
    target_sources(${name} PRIVATE tests/tlbf_test_arm3.c) # tests/tlbf_test_arm3.h
  endif()
  target_include_directories(${name} PRIVATE tests)
  target_link_libraries(${name} PRIVATE tlbf_core tlbf_qpbench PkgConfig::CMOCKA)
  if(src MATCHES "\\.cpp$")
    target_link_libraries(${name} PRIVATE SimTKsimbody SimTKmath SimTKcommon)
  endif()
  if(name STREQUAL "test_mujoco_paths")
    target_link_libraries(${name} PRIVATE tlbf_mujoco_rig)
  endif()
  tlbf_c_target(${name})
  target_compile_definitions(${name} PRIVATE TLBF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    TLBF_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}" TLBF_REFERENCE_DATA_DIR="${TLBF_REFERENCE_DATA}")
  if(TLBF_SANITIZE)
    # sanitizer runs look for memory errors; the release run checks the figures
    # at full size, so long sweeps may be shortened there (TLBF_SANITIZED)
    target_compile_definitions(${name} PRIVATE TLBF_SANITIZED=1)
  endif()
  set(_test_env "TLBF_EXE=$<TARGET_FILE:tlbf>;CMOCKA_MESSAGE_OUTPUT=stdout")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${_test_env}" SKIP_RETURN_CODE 77
    TIMEOUT 900)
  # re-read when the file changes, so a new reference group is registered
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${src})
  file(STRINGS ${src} _has_reference_group REGEX "return tlbf_test_main\\(")
  if(_has_reference_group)
    add_test(NAME ${name}_reference COMMAND ${name} --reference)
    set_tests_properties(${name}_reference PROPERTIES ENVIRONMENT "${_test_env}"
      SKIP_RETURN_CODE 77 LABELS reference TIMEOUT 900)
  endif()
endforeach()

# --- the viewer page in a real browser (tests/browser/view_test.js, docs/views.md):
# headless chromium driven by playwright-core from npm (scripts/run.sh installs both);
# it reports Skipped (77) when either is missing.
find_program(TLBF_NODE node)
find_program(TLBF_CHROMIUM NAMES chromium chromium-browser)
if(TLBF_NODE)
  add_test(NAME browser_view COMMAND ${TLBF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/browser/view_test.js)
  set_tests_properties(browser_view PROPERTIES ENVIRONMENT
    "TLBF_EXE=$<TARGET_FILE:tlbf>;TLBF_CHROMIUM=${TLBF_CHROMIUM};TLBF_REFERENCE_DATA=${TLBF_REFERENCE_DATA}"
    SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# --- benchmarks: every benchmarks/<name>/ is one executable bench_<name>
file(GLOB TLBF_BENCH_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS benchmarks/*)
foreach(dir ${TLBF_BENCH_DIRS})
  if(IS_DIRECTORY ${dir})
    get_filename_component(name ${dir} NAME)
    file(GLOB _bsrc CONFIGURE_DEPENDS ${dir}/bench_*.c ${dir}/bench_*.cpp)
    if(_bsrc)
      add_executable(bench_${name} ${_bsrc})
      target_link_libraries(bench_${name} PRIVATE tlbf_core tlbf_qpbench SimTKsimbody SimTKmath SimTKcommon)
      tlbf_c_target(bench_${name})
      target_compile_options(bench_${name} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wno-unused-parameter -Wno-deprecated-copy>)
      target_compile_definitions(bench_${name} PRIVATE TLBF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
      if(name STREQUAL "paths" AND TLBF_HAVE_MUJOCO)
        target_link_libraries(bench_${name} PRIVATE tlbf_mujoco_rig)
        target_compile_definitions(bench_${name} PRIVATE TLBF_HAVE_MUJOCO=1)
      endif()
    endif()
  endif()
endforeach()

# --- fuzzing (clang only): every tests/fuzz/fuzz_<name>.c is one libFuzzer
# executable; `fuzz_targets` builds them all and tests/fuzz/run.sh runs them
# (docs/fuzzing.md). The libraries carry -fsanitize=fuzzer-no-link (above) so
# libFuzzer sees their edges; the executables add the libFuzzer main, and
# with TLBF_SANITIZE ASan + UBSan turn every memory error into a finding.
if(TLBF_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TLBF_FUZZ needs clang: CC=clang CXX=clang++ cmake ... -DTLBF_FUZZ=ON")
  endif()
  add_custom_target(fuzz_targets)
  file(GLOB TLBF_FUZZ_SOURCES CONFIGURE_DEPENDS tests/fuzz/fuzz_*.c)
  foreach(src ${TLBF_FUZZ_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE tests/fuzz)
    if(name MATCHES "^fuzz_(vtp|mesh)$")
      target_link_libraries(${name} PRIVATE tlbf_meshes) # meshes/ alone: quick to build
    else()
      target_link_libraries(${name} PRIVATE tlbf_core)
    endif()
    tlbf_c_target(${name})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_targets ${name})
  endforeach()
endif()
