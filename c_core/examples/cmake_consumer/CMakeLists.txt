# A firmware-style project that uses the installed C core through find_package (CI:
# .ci/c_checks.sh installs the core for double and float and builds this against each).
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/opt/pyfc_core [-Dpyfc_core_REQUIRE_REAL_FLOAT=ON]
cmake_minimum_required(VERSION 3.16...3.31)
project(pyfc_core_consumer LANGUAGES C)

find_package(pyfc_core 0.1 REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE pyfc::core)
# what the program prints is checked against the package's own record of its build
target_compile_definitions(consumer PRIVATE EXPECT_FLOAT=$<BOOL:${pyfc_core_REAL_FLOAT}>)
