#!/usr/bin/env bash
# c_checks.sh - every check of the C core; stops at the first failure.
#
#   .ci/c_checks.sh [PYTHON]      PYTHON (or $PYTHON, default python3) must import
#                                 numpy; it runs the golden-vector generator.
#   FC_BUILD_ROOT=dir             where builds go (default c_core/build, git-ignored)
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
PY="${1:-${PYTHON:-python3}}"
BUILD_ROOT="${FC_BUILD_ROOT:-$PWD/c_core/build}"
MAKE=(make --no-print-directory -C c_core)
n_stage=0

stage() {
    n_stage=$((n_stage + 1))
    printf '\n==== [%d] %s ====\n' "$n_stage" "$1"
}

for cc in gcc clang; do
    for real in double float; do
        stage "make test CC=$cc REAL=$real"
        "${MAKE[@]}" test CC="$cc" REAL="$real" BUILD="$BUILD_ROOT/$cc-$real"
    done
done

stage "make test CC=gcc REAL=float PLANT=float (the firmware's on-target plant model in float)"
"${MAKE[@]}" test CC=gcc REAL=float PLANT=float BUILD="$BUILD_ROOT/gcc-float-plant-float"

stage "make test CC=gcc REAL=float -DFC_CAN_MAX_DATA=8 (classic CAN only, the firmware's frame buffers)"
"${MAKE[@]}" test CC=gcc REAL=float EXTRA_CFLAGS=-DFC_CAN_MAX_DATA=8 BUILD="$BUILD_ROOT/gcc-float-classic"

for cc in gcc clang; do
    stage "make test SAN=1 CC=$cc REAL=double (ASan + UBSan)"
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1 \
        "${MAKE[@]}" test SAN=1 CC="$cc" REAL=double BUILD="$BUILD_ROOT/$cc-double-san"
done

stage "make golden-test PYTHON=$PY (gcc, double, ASan + UBSan)"
"${MAKE[@]}" golden-test SAN=1 CC=gcc REAL=double PYTHON="$PY" BUILD="$BUILD_ROOT/golden-gcc-double-san"

stage "make arm (Cortex-M4F, float, no heap, no stdio)"
"${MAKE[@]}" arm ARM_BUILD="$BUILD_ROOT/arm-cortex-m4f"

stage "make float-vs-double (Examples 1/2 closed loops, float vs double checkpoints)"
"${MAKE[@]}" float-vs-double FVD_BUILD="$BUILD_ROOT/float-vs-double"

stage "make gcc-vs-clang (Examples 1/2 closed loops at -O2, double and float: bit for bit)"
"${MAKE[@]}" gcc-vs-clang GVC_BUILD="$BUILD_ROOT/gcc-vs-clang"
"${MAKE[@]}" gcc-vs-clang GVC_BUILD="$BUILD_ROOT/gcc-vs-clang-float" GVC_FLAGS=-DFC_REAL_FLOAT

stage "make stack-budget (Cortex-M4F, firmware capacities: step stack <= 1024 B, no heap/stdio)"
"${MAKE[@]}" stack-budget MEMREPORT_OUT="$BUILD_ROOT/memory-report"

stage "make memory-report"
"${MAKE[@]}" memory-report MEMREPORT_OUT="$BUILD_ROOT/memory-report"

for real in OFF ON; do
    stage "CMake build + ctest (FC_REAL_FLOAT=$real)"
    cmake -S c_core -B "$BUILD_ROOT/cmake-$real" -DFC_REAL_FLOAT="$real" >/dev/null
    cmake --build "$BUILD_ROOT/cmake-$real" -j2 >/dev/null
    ctest --test-dir "$BUILD_ROOT/cmake-$real" --output-on-failure
done

stage "CMake package: install, find_package(pyfc_core) from a consumer (double, float), a float/double mismatch refused"
for real in OFF ON; do
    cmake -S c_core -B "$BUILD_ROOT/pkg-core-$real" -DFC_REAL_FLOAT="$real" -DFC_BUILD_TESTS=OFF >/dev/null
    cmake --build "$BUILD_ROOT/pkg-core-$real" -j2 >/dev/null
    cmake --install "$BUILD_ROOT/pkg-core-$real" --prefix "$BUILD_ROOT/pkg-prefix-$real" >/dev/null
    cmake -S c_core/examples/cmake_consumer -B "$BUILD_ROOT/pkg-consumer-$real" \
        -DCMAKE_PREFIX_PATH="$BUILD_ROOT/pkg-prefix-$real" -Dpyfc_core_REQUIRE_REAL_FLOAT="$real" >/dev/null
    cmake --build "$BUILD_ROOT/pkg-consumer-$real" >/dev/null
    "$BUILD_ROOT/pkg-consumer-$real/consumer"
done
if cmake -S c_core/examples/cmake_consumer -B "$BUILD_ROOT/pkg-consumer-mismatch" \
        -DCMAKE_PREFIX_PATH="$BUILD_ROOT/pkg-prefix-OFF" -Dpyfc_core_REQUIRE_REAL_FLOAT=ON >/dev/null 2>&1; then
    echo "c_checks: a float consumer found the double core" >&2
    exit 1
fi

stage "fuzzing: every c_core/fuzz target for ${FUZZ_SECONDS:-30} s from its seed corpus (libFuzzer, ASan + UBSan)"
"${MAKE[@]}" -C fuzz smoke SECONDS="${FUZZ_SECONDS:-30}" BUILD="$BUILD_ROOT/fuzz"

printf '\n==== C checks: all %d stages passed ====\n' "$n_stage"
