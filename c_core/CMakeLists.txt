# CMakeLists.txt - the pyfc C core as a CMake project (the Makefile is the
# reference build used by .ci/c_checks.sh; this one is for integrators).
#
#   cmake -S c_core -B build/cm [-DFC_REAL_FLOAT=ON] [-DFC_PLANT_FLOAT=ON] && cmake --build build/cm -j
#   ctest --test-dir build/cm --output-on-failure
#
# Target: fccore (static library), also as pyfc::core. Its include directory (include/, so
# #include "pyfc/fc.h"), FC_REAL_FLOAT and FC_PLANT_FLOAT are PUBLIC: a consumer
# compiled against a float library sees fc_real = float too. Capacities (fc_config.h)
# can be overridden with FC_CAPACITY_DEFINES, e.g.
#   -DFC_CAPACITY_DEFINES="FC_MAX_ORDER=3;FC_MAX_NEIGHBOURS=4"
# (PUBLIC as well: struct layouts depend on them).
#
# As a package (examples/cmake_consumer):
#   cmake -S c_core -B build/cm -DFC_REAL_FLOAT=ON -DFC_BUILD_TESTS=OFF && cmake --build build/cm
#   cmake --install build/cm --prefix /opt/pyfc_core
#   # a firmware's CMakeLists.txt: find_package(pyfc_core 0.1 REQUIRED) ... target_link_libraries(fw PRIVATE pyfc::core)
# The package records how it was built (pyfc_core_REAL_FLOAT, pyfc_core_PLANT_FLOAT); a consumer that
# sets pyfc_core_REQUIRE_REAL_FLOAT to ON or OFF before find_package gets an error on a mismatch.
# Or without installing: add_subdirectory(path/to/c_core) gives pyfc::core as well.
cmake_minimum_required(VERSION 3.16...3.31)
project(pyfc_core VERSION 0.1 LANGUAGES C)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "build type (default RelWithDebInfo: -O2)" FORCE)
endif()

option(FC_REAL_FLOAT "fc_real = float (single precision) instead of double" OFF)
option(FC_PLANT_FLOAT "fc_plant_real = float: the plant model in single precision (on-target models)" OFF)
option(FC_BUILD_TESTS "build the tests/test_*.c programs and register them with ctest" ON)
option(FC_WERROR "treat warnings as errors (GNU/Clang)" ON)
set(FC_CAPACITY_DEFINES "" CACHE STRING "capacity overrides for fc_config.h, e.g. FC_MAX_ORDER=3;FC_MAX_RULES=5")

file(GLOB FC_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.c")
list(SORT FC_SOURCES)

include(GNUInstallDirs)
add_library(fccore STATIC ${FC_SOURCES})
add_library(pyfc::core ALIAS fccore)
target_include_directories(fccore
    PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
    PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
set_target_properties(fccore PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF EXPORT_NAME core)
target_compile_features(fccore PUBLIC c_std_99)
if(FC_REAL_FLOAT)
    target_compile_definitions(fccore PUBLIC FC_REAL_FLOAT)
endif()
if(FC_PLANT_FLOAT)
    target_compile_definitions(fccore PUBLIC FC_PLANT_FLOAT)
endif()
if(FC_CAPACITY_DEFINES)
    target_compile_definitions(fccore PUBLIC ${FC_CAPACITY_DEFINES})
endif()

# the same warning set as the Makefile
set(FC_WARNINGS "")
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    set(FC_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow
                    -Wcast-qual -Wstrict-prototypes)
    if(FC_WERROR)
        list(APPEND FC_WARNINGS -Werror)
    endif()
endif()
target_compile_options(fccore PRIVATE ${FC_WARNINGS})

# libm (not a separate library on every platform)
include(CheckLibraryExists)
check_library_exists(m cos "" FC_HAVE_LIBM)
if(FC_HAVE_LIBM)
    target_link_libraries(fccore PUBLIC m)
endif()

# ---- the package: find_package(pyfc_core) -> pyfc::core
include(CMakePackageConfigHelpers)
set(FC_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/pyfc_core")
install(TARGETS fccore EXPORT pyfc_coreTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}"
        INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(DIRECTORY include/pyfc DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}" FILES_MATCHING PATTERN "*.h")
install(EXPORT pyfc_coreTargets NAMESPACE pyfc:: DESTINATION "${FC_CMAKE_DIR}")
configure_package_config_file(cmake/pyfc_coreConfig.cmake.in "${CMAKE_CURRENT_BINARY_DIR}/pyfc_coreConfig.cmake"
                              INSTALL_DESTINATION "${FC_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/pyfc_coreConfigVersion.cmake"
                                 COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/pyfc_coreConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/pyfc_coreConfigVersion.cmake" DESTINATION "${FC_CMAKE_DIR}")

if(FC_BUILD_TESTS)
    enable_testing()
    file(GLOB FC_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.c")
    list(SORT FC_TESTS)
    foreach(src IN LISTS FC_TESTS)
        get_filename_component(name "${src}" NAME_WE)
        add_executable(${name} "${src}")
        # some tests exercise the private headers (fc_jet.h, fc_math.h)
        target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src"
                                                   "${CMAKE_CURRENT_SOURCE_DIR}/tests")
        set_target_properties(${name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
        target_compile_options(${name} PRIVATE ${FC_WARNINGS})
        target_link_libraries(${name} PRIVATE fccore)
        add_test(NAME ${name} COMMAND ${name})
        set_tests_properties(${name} PROPERTIES TIMEOUT 300)
    endforeach()
endif()
