#!/usr/bin/env bash
# memory_report.sh - RAM/flash/stack footprint of the pyfc C core.
#
#   tools/memory_report.sh [--check] [--budget BYTES] [--out DIR]
#
#   1. host (CC, default cc): tools/sizes.c for {default, firmware} capacities
#      x {double, float}: sizeof of the main types, fc_agent_workspace_size.
#   2. Cortex-M4F (ARM_PREFIX, default arm-none-eabi-): every src/*.c with
#      -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -DFC_REAL_FLOAT
#      -DFC_PLANT_FLOAT (the firmware example's on-target plant model in float too)
#      -O2 -fstack-usage -fcallgraph-info=su and the firmware capacities:
#      the target's type sizes, arm-none-eabi-size of every object and the
#      total, the .su frame of every function (sorted), the worst-case stack
#      of fc_agent_step and fc_network_step from the call graph (-fcallgraph-info),
#      and the undefined symbols (libm / libc / compiler runtime).
#   --check: exit 1 if the worst-case stack of fc_agent_step exceeds --budget
#      (default 1024 bytes), if any frame is dynamic or the call graph has a
#      cycle / indirect call reachable from the roots (fc_agent_step, ...), or if
#      a heap or stdio symbol is referenced.
#
# Functions outside the core (libm, memcpy/memset) have no .su: each is
# counted as LIBM_STACK bytes (default 128). Measured on newlib 4.x
# (thumb/v7e-m+fp/hard) from the prologues: cbrtf 8 B, tanhf 16 B, expf 16 B,
# sqrtf 16 B, powf 24 B + __ieee754_powf 48 B; 128 B covers each chain.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CC="${CC:-cc}"
ARM_PREFIX="${ARM_PREFIX:-arm-none-eabi-}"
LIBM_STACK="${LIBM_STACK:-128}"
OUT="$HERE/build/memory-report"
BUDGET=1024
CHECK=0
while [ $# -gt 0 ]; do
    case "$1" in
        --check) CHECK=1 ;;
        --budget) BUDGET="$2"; shift ;;
        --out) OUT="$2"; shift ;;
        -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
        *) echo "memory_report.sh: unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done

FIRMWARE_CAPS=(-DFC_MAX_ORDER=3 -DFC_MAX_NEIGHBOURS=4 -DFC_MAX_RULES=5 -DFC_QUANT_MAX_LEVELS=64 -DFC_CAN_MAX_DATA=8)
WARN=(-Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow -Wcast-qual -Wstrict-prototypes -Werror)
ARM_FLAGS=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c99 -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -O2
           -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su)
FORBIDDEN="malloc calloc realloc free sbrk _sbrk _sbrk_r _malloc_r _calloc_r _realloc_r _free_r
printf puts putchar fprintf sprintf snprintf vprintf vfprintf vsprintf vsnprintf fwrite fputs fputc
putc fflush fopen stdout stderr stdin _impure_ptr _global_impure_ptr iprintf siprintf _printf_r _puts_r"
mkdir -p "$OUT"
status=0

echo "#### pyfc C core memory report"
echo "# host CC: $("$CC" --version | head -1)"
echo "# arm CC:  $("${ARM_PREFIX}gcc" --version | head -1)"

# ---------------------------------------------------------------- 1. host
for caps in default firmware; do
    for real in double float; do
        flags=()
        [ "$caps" = firmware ] && flags+=("${FIRMWARE_CAPS[@]}")
        [ "$real" = float ] && flags+=(-DFC_REAL_FLOAT)
        exe="$OUT/sizes-host-$caps-$real"
        "$CC" -std=c99 -O2 "${WARN[@]}" "${flags[@]}" -I"$HERE/include" -I"$HERE/src" \
            "$HERE/tools/sizes.c" "$HERE"/src/*.c -lm -o "$exe"
        echo
        echo "== host, $caps capacities, $real ${flags[*]}"
        "$exe" | sed 's/^/    /'
    done
done

# ----------------------------------------------------------- 2. Cortex-M4F
A="$OUT/arm"
rm -rf "$A"
mkdir -p "$A"
objs=()
for src in "$HERE"/src/*.c; do
    base="$(basename "$src" .c)"
    (cd "$A" && "${ARM_PREFIX}gcc" "${ARM_FLAGS[@]}" "${WARN[@]}" "${FIRMWARE_CAPS[@]}" \
        -I"$HERE/include" -I"$HERE/src" -c "$src" -o "$A/$base.o")
    objs+=("$A/$base.o")
done
"${ARM_PREFIX}gcc" -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c99 -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -O2 \
    "${WARN[@]}" "${FIRMWARE_CAPS[@]}" -DFC_SIZES_LAYOUT_ONLY -I"$HERE/include" \
    -c "$HERE/tools/sizes.c" -o "$A/sizes_layout.o"
rm -f "$A/sizes_layout.su" "$A/sizes_layout.ci"

echo
echo "== Cortex-M4F, firmware capacities (${FIRMWARE_CAPS[*]}), float"
echo "-- type sizes on the target (bytes)"
"${ARM_PREFIX}nm" -S "$A/sizes_layout.o" | awk '
    function hex(h,   i, v) { v = 0; h = tolower(h); for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789abcdef", substr(h, i, 1)) - 1; return v }
    $4 ~ /^fc_sizeof_/ { sub(/^fc_sizeof_/, "", $4); printf "    sizeof(%s) %d\n", $4, hex($2) }'
echo "-- workspace: the host float/firmware numbers above (fc_real elements x 4 bytes)"

echo "-- ${ARM_PREFIX}size (bytes)"
"${ARM_PREFIX}size" "${objs[@]}" | sed "s|$A/||; s/^/    /"
"${ARM_PREFIX}size" "${objs[@]}" | awk 'NR > 1 {t += $1; d += $2; b += $3}
    END {printf "    total: text %d  data %d  bss %d  (flash text+data %d, RAM data+bss %d)\n", t, d, b, t + d, d + b}'

echo "-- stack frames from -fstack-usage (bytes, every function, largest first)"
cat "$A"/*.su | awk -F'\t' '{n = split($1, p, ":"); printf "    %6d  %-8s %-28s %s\n", $2, $3, p[n], p[1]}' \
    | sed "s|$HERE/||" | sort -k1,1nr
if cat "$A"/*.su | awk -F'\t' '$3 !~ /^static$/' | grep -q .; then
    echo "    WARNING: dynamic or bounded frames:"; cat "$A"/*.su | awk -F'\t' '$3 !~ /^static$/' | sed 's/^/      /'
    status=1
fi

echo "-- worst-case stack from the call graph (-fcallgraph-info=su; external callees = $LIBM_STACK B each)"
cat "$A"/*.ci > "$A/callgraph.ci"
# nodes: title -> bytes (defined in the core) ; edges: source -> targets
cg_awk='
function short(t,   n, p) { n = split(t, p, ":"); return p[n] }
function worst(f, depth,   own, best, bp, i, n, cs, c, w) {
    if (f in memo) return memo[f]
    if (depth > 200 || (f in onstack)) { cycle = cycle " " short(f); return 0 }
    onstack[f] = 1
    if (f in indir) indirect = indirect " " short(f)
    if (f in sz) own = sz[f]; else { own = libm; ext[short(f)] = 1 }
    best = 0; bp = ""
    n = split(adj[f], cs, " ")
    for (i = 1; i <= n; i++) {
        c = cs[i]
        if (c == "") continue
        w = worst(c, depth + 1)
        if (w > best) { best = w; bp = path[c] }
    }
    delete onstack[f]
    memo[f] = own + best
    path[f] = short(f) "(" own ")" (bp == "" ? "" : " > " bp)
    return memo[f]
}
/^node:/ {
    t = $0; sub(/.*title: "/, "", t); sub(/".*/, "", t)
    if (match($0, /[0-9]+ bytes/)) { b = substr($0, RSTART, RLENGTH); sub(/ bytes/, "", b); sz[t] = b + 0; byname[short(t)] = t }
    if ($0 ~ /indirect/) indir[t] = 1
}
/^edge:/ {
    s = $0; sub(/.*sourcename: "/, "", s); sub(/".*/, "", s)
    d = $0; sub(/.*targetname: "/, "", d); sub(/".*/, "", d)
    if (d ~ /__indirect_call/) { indir[s] = 1; anyind[short(s)] = 1 }
    if (index(" " adj[s] " ", " " d " ") == 0) adj[s] = adj[s] " " d
}
END {
    for (r = 1; r <= nroots; r++) {
        f = roots[r]
        if (!(f in sz) && (f in byname)) f = byname[f]
        if (!(f in sz)) { printf "    %s: not found\n", f; continue }
        w = worst(f, 0)
        printf "    %-16s worst case %5d B: %s\n", short(f), w, path[f]
        result[short(f)] = w
    }
    e = ""; for (x in ext) e = e " " x
    printf "    external callees counted at %d B:%s\n", libm, e
    if (cycle != "") printf "    WARNING: recursion through:%s\n", cycle
    if (indirect != "") printf "    WARNING: indirect calls in:%s\n", indirect
    o = ""; for (x in anyind) if (index(" " indirect " ", " " x " ") == 0) o = o " " x
    if (o != "") printf "    not reached from these roots, indirect calls in:%s (fc_secoc: the firmware'"'"'s own MAC function, whose stack adds to theirs)\n", o
    printf "RESULT %d %d %d\n", result["fc_agent_step"], result["fc_network_step"], (cycle != "" || indirect != "")
}'
cg_out="$(awk -v libm="$LIBM_STACK" -v nroots=7 \
    'BEGIN { split("fc_agent_step fc_network_step fc_agent_eval fc_quantizer_step fc_can_unpack fc_plant_rk4 fc_agent_init", roots, " ") }'"$cg_awk" \
    "$A/callgraph.ci")"
echo "$cg_out" | grep -v '^RESULT'
read -r _ step_stack net_stack cg_bad <<<"$(echo "$cg_out" | grep '^RESULT')"
echo "    fc_agent_step (one agent, the step):  $step_stack B   budget $BUDGET B"
echo "    fc_network_step (all agents, 1 call): $net_stack B"

echo "-- undefined symbols of the core (libm / libc / compiler runtime)"
"${ARM_PREFIX}nm" -u "${objs[@]}" | awk 'NF == 2 {print $2}' | grep -v '^fc_' | sort -u | tr '\n' ' ' | fold -s -w 96 | sed 's/^/    /'
echo
bad="$("${ARM_PREFIX}nm" -u "${objs[@]}" | awk 'NF == 2 {print $2}' | sort -u | grep -Fx $(printf -- '-e %s ' $FORBIDDEN) || true)"
if [ -n "$bad" ]; then
    echo "    FORBIDDEN (heap / stdio) symbols referenced:" $bad
    status=1
else
    echo "    no heap or stdio symbols referenced"
fi

if [ "$CHECK" = 1 ]; then
    echo
    [ "${cg_bad:-1}" = 0 ] || { echo "stack-budget: the call graph has recursion or indirect calls" >&2; status=1; }
    if [ "${step_stack:-0}" -le 0 ] || [ "$step_stack" -gt "$BUDGET" ]; then
        echo "stack-budget: FAIL worst-case fc_agent_step stack $step_stack B > $BUDGET B" >&2
        status=1
    else
        echo "stack-budget: OK worst-case fc_agent_step stack $step_stack B <= $BUDGET B (fc_network_step: $net_stack B)"
    fi
    [ "$status" = 0 ] || echo "stack-budget: FAILED" >&2
    exit "$status"
fi
exit 0
