#!/bin/bash
# run.sh - build the host tool, the generated CAN vectors and the Cortex-M4F
# firmware (Example 1, agent 1), run it under qemu-system-arm -M mps2-an386
# with the insncount TCG plugin, compare every reported value with the host
# float32 build, and print instructions per fc_agent_step (n = 2, n = 3) and
# per fc_quantizer_step (hysteresis, log).
#
#   ./run.sh            exit 0: comparison within tolerance, "done" seen
#   B=dir ./run.sh      build directory (default build/)
# Exit 125 when a tool is missing, 1 on any failure.
#
# Tolerance: the firmware links newlib's libm, the host glibc's; expf, cbrtf,
# powf (the quantizer levels) differ in the last bits, so bit-exact is not
# expected for u and q(u). A value passes when |fw - host| <= ABS + REL |host|.
set -euo pipefail
cd "$(dirname "$0")"
ABS_TOL=${ABS_TOL:-1e-6}
REL_TOL=${REL_TOL:-1e-5}
TICKS=${TICKS:-2000}
B=${B:-build}
for t in arm-none-eabi-gcc qemu-system-arm gcc make; do
    command -v "$t" >/dev/null || { echo "run.sh: $t missing (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc make)" >&2; exit 125; }
done

make -s B="$B" TICKS="$TICKS" all
"$B/host_vectors" sizes

sym() { arm-none-eabi-nm "$B/fw.elf" | awk -v s="$1" '$3 == s { print "0x" $1 }'; }
start=$(sym fw_bench_begin) end=$(sym fw_bench_end)
[ -n "$start" ] && [ -n "$end" ] || { echo "run.sh: marker symbols not found" >&2; exit 1; }
rm -f "$B/plugin.log"
rc=0
timeout 120 qemu-system-arm -M mps2-an386 -display none -monitor none -serial none \
    -chardev stdio,id=sh0 -semihosting-config enable=on,target=native,chardev=sh0 \
    -kernel "$B/fw.elf" -plugin "$B/insncount.so,start=$start,end=$end" \
    -d plugin -D "$B/plugin.log" </dev/null >"$B/fw_out.txt" || rc=$?
grep -v '^ck ' "$B/fw_out.txt" || true
echo "firmware: $(grep -c '^ck ' "$B/fw_out.txt" || true) checkpoint lines (in $B/fw_out.txt), qemu exit $rc"
fail=0
[ "$rc" = 0 ] || { echo "run.sh: qemu/firmware exit status $rc" >&2; fail=1; }
grep -q '^done$' "$B/fw_out.txt" || { echo "run.sh: firmware did not print done" >&2; fail=1; }

# ---- comparison with the host float32 build
"$B/host_vectors" compare "$B/fw_out.txt" "$TICKS" "$ABS_TOL" "$REL_TOL" || fail=1

# ---- instruction counts: windows in the order of the "bench NAME COUNT" lines;
# window 0 (calib) is the empty marker pair, subtracted from every other window
if [ -s "$B/plugin.log" ]; then
    mapfile -t w < <(sed -n 's/^window [0-9]*: //p' "$B/plugin.log")
    echo "qemu: $(grep '^insns total' "$B/plugin.log"), $(grep '^windows' "$B/plugin.log")"
    i=0 calib=0
    while read -r _ name count; do
        vals=("${w[@]:$i:$count}")
        i=$((i + count))
        if [ "$name" = calib ]; then calib=${vals[0]}; echo "insns marker overhead $calib"; continue; fi
        if [ "${#vals[@]}" -ne "$count" ]; then echo "run.sh: $name: ${#vals[@]} windows, expected $count" >&2; fail=1; continue; fi
        printf '%s\n' "${vals[@]}" | awk -v c="$calib" '{ print $1 - c }' | sort -n | awk -v name="$name" '
            { v[NR] = $1 }
            END { med = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
                  printf "insns %s min %d median %d max %d (n %d)\n", name, v[1], med, v[NR], NR }'
    done < <(grep '^bench ' "$B/fw_out.txt")
else
    echo "run.sh: no plugin log" >&2; fail=1
fi

# ---- stack usage of the core (-fstack-usage, firmware flags and capacities)
echo "stack frames (.su, bytes): $(cat "$B"/arm/*.su | grep -E ':(fc_agent_step|fc_agent_eval|fc_quantizer_step|fc_can_unpack|fc_plant_rk4)\s' | sed 's|^.*/||' | awk '{printf "%s %s %s; ", $1, $2, $3}')"
echo "largest frames of the core (.su): $(cat "$B"/arm/fc_*.su | sort -k2,2nr | head -6 | sed 's|^.*/||' | awk '{printf "%s %s; ", $1, $2}')"
echo "external symbols the core references (arm-none-eabi-nm -u, fc_* internal ones omitted):" \
    $(arm-none-eabi-nm -u "$B"/arm/fc_*.o | awk 'NF && $NF !~ /:$/ && $NF !~ /^fc_/ {print $NF}' | sort -u | tr '\n' ' ')
arm-none-eabi-size "$B/fw.elf" | tail -1 | awk '{print "fw.elf: text " $1 " data " $2 " bss " $3}'

if [ "$fail" = 0 ]; then echo "run.sh: PASS"; else echo "run.sh: FAIL"; fi
exit $fail
