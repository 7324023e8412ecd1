# armcap: low-cost arm motion capture (Bonnet et al.) as a Debian appliance.
cmake_minimum_required(VERSION 3.25)
project(armcap VERSION 0.1.0 DESCRIPTION "Affordable arm motion capture with one RGB-D camera" LANGUAGES CXX)

# An appliance for Debian: install under /usr unless told otherwise, so that the systemd unit,
# the package and a `cmake --install` agree on where armcapd lives.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(ARMCAP_WITH_OPENNI2 "Build the OpenNI2 camera backend" ON)
option(ARMCAP_WITH_FREENECT "Build the libfreenect (Kinect v1) camera backend" ON)
option(ARMCAP_WITH_GPIOD "Build the libgpiod GPIO backend" ON)
option(ARMCAP_WITH_HUB "Build armcap-hub, the clinic's puller into PostgreSQL (needs libpq)" ON)
option(ARMCAP_BUILD_TESTS "Build the tests and benchmarks" ON)
option(ARMCAP_SANITIZE "Build with ASan and UBSan" OFF)
option(ARMCAP_TSAN "Build with ThreadSanitizer (not with ARMCAP_SANITIZE)" OFF)
option(ARMCAP_FUZZ "Also build the libFuzzer targets (needs clang++-14)" OFF)

# Warnings for our own code only; vendor headers come in as SYSTEM includes.
add_library(armcap_warnings INTERFACE)
target_compile_options(armcap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-ignored-attributes)
# Sanitizers (tests/sanitize.sh): undefined behaviour stops the test like a memory error does.
if(ARMCAP_SANITIZE OR ARMCAP_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ARMCAP_TSAN)
  if(ARMCAP_SANITIZE OR ARMCAP_FUZZ)
    message(FATAL_ERROR "ARMCAP_TSAN cannot be combined with ARMCAP_SANITIZE or ARMCAP_FUZZ")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
# Fuzzing (tests/fuzz): coverage feedback everywhere; libFuzzer's main() only in fuzz_*.
if(ARMCAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ARMCAP_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=fuzzer-no-link)
endif()

# Dependencies: all Debian 12 packages (deploy/bootstrap.sh installs them).
find_package(PkgConfig REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs video calib3d aruco)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(GNUTLS REQUIRED IMPORTED_TARGET gnutls)  # armcapd's self-made TLS certificate
if(ARMCAP_WITH_OPENNI2)
  pkg_check_modules(OPENNI2 IMPORTED_TARGET libopenni2)
  if(NOT OPENNI2_FOUND)
    message(STATUS "OpenNI2 not found: the openni2 camera backend is left out")
    set(ARMCAP_WITH_OPENNI2 OFF)
  endif()
endif()
if(ARMCAP_WITH_FREENECT)
  pkg_check_modules(FREENECT IMPORTED_TARGET libfreenect)
  if(NOT FREENECT_FOUND)
    message(STATUS "libfreenect not found: the freenect camera backend is left out")
    set(ARMCAP_WITH_FREENECT OFF)
  endif()
endif()
if(ARMCAP_WITH_GPIOD)
  pkg_check_modules(GPIOD IMPORTED_TARGET libgpiodcxx)
  if(NOT GPIOD_FOUND)
    message(STATUS "libgpiodcxx not found: the gpiod GPIO backend is left out")
    set(ARMCAP_WITH_GPIOD OFF)
  endif()
endif()

if(ARMCAP_WITH_HUB)
  pkg_check_modules(LIBPQ IMPORTED_TARGET libpq)
  find_package(OpenSSL)
  if(NOT LIBPQ_FOUND OR NOT OPENSSL_FOUND)
    message(STATUS "libpq or OpenSSL not found: armcap-hub is left out")
    set(ARMCAP_WITH_HUB OFF)
  endif()
endif()

# armcap_library(NAME ROOT <include root> SOURCES ... [PUBLIC ...] [PRIVATE ...])
# One static library per concern, with our warnings and the include root of its layer.
function(armcap_library name)
  cmake_parse_arguments(ARG "" "ROOT" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  add_library(armcap::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC ${ARG_ROOT})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE armcap_warnings ${ARG_PRIVATE})
endfunction()

# armcap_camera_backend(NAME LIBRARY): a camera backend this build has, called from its hal/
# folder. The camera factory and `armcap cameras` link LIBRARY and compile with
# ARMCAP_HAVE_<NAME>=1; its row in daemon/include/armcap/daemon/camera_backends.h names it.
function(armcap_camera_backend name library)
  string(TOUPPER "${name}" upper)
  set_property(GLOBAL APPEND PROPERTY ARMCAP_CAMERA_BACKEND_LIBRARIES ${library})
  set_property(GLOBAL APPEND PROPERTY ARMCAP_CAMERA_BACKEND_DEFINITIONS ARMCAP_HAVE_${upper}=1)
endfunction()

# Data shipped with the sources (tests/data) and the version, for every target.
set(ARMCAP_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tests/data)

# Every install() rule without a component is the kiosk's (deploy/CMakeLists.txt packages
# "kiosk" and "hub" apart).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME kiosk)

# Dependency direction (house style): algo <- nothing of ours; hal <- nothing of ours;
# daemon joins them. Each has its own include root, so a wrong-way include fails.
add_subdirectory(algo)
add_subdirectory(hal)
add_subdirectory(daemon)
add_subdirectory(deploy)

if(ARMCAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  add_subdirectory(tests)
endif()
