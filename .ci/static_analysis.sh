#!/usr/bin/env bash
# static_analysis.sh - the C core under three static analysers, in double and float;
# any finding fails. Suppressions live next to the code they concern, each with its
# reason (cppcheck: // cppcheck-suppress ID ; -fanalyzer: none needed today).
#
#   .ci/static_analysis.sh        needs cppcheck, gcc >= 10 and clang
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../c_core"

INC=(-Iinclude -Isrc)
fail=0
for real in double float; do
    defs=()
    [[ $real == float ]] && defs=(-DFC_REAL_FLOAT)

    echo "== cppcheck ($real)"
    # warning/style/performance/portability; missingIncludeSystem: libc's headers are not given to it
    cppcheck --std=c99 --enable=warning,style,performance,portability --inline-suppr --error-exitcode=1 -q \
        --suppress=missingIncludeSystem "${defs[@]}" "${INC[@]}" src/*.c || fail=1

    echo "== gcc -fanalyzer ($real)"
    for f in src/*.c; do
        gcc -std=c99 -O2 -fanalyzer -Wall -Wextra -Werror "${defs[@]}" "${INC[@]}" -c "$f" -o /dev/null || fail=1
    done

    echo "== clang --analyze ($real)"
    for f in src/*.c; do
        clang --analyze -Xanalyzer -analyzer-werror -std=c99 "${defs[@]}" "${INC[@]}" "$f" -o /dev/null || fail=1
    done
done
if [[ $fail != 0 ]]; then
    echo "static analysis: findings above" >&2
    exit 1
fi
echo "static analysis: cppcheck, gcc -fanalyzer and clang --analyze clean on c_core/src (double and float)"
