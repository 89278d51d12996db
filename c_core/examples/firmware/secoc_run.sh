#!/bin/bash
# secoc_run.sh - instructions per fc_secoc_protect / fc_secoc_unpack on the
# Cortex-M4F (secoc_fw.c under qemu-system-arm -M mps2-an386, the insncount TCG
# plugin; arm-none-eabi-gcc -O2, float, CAN FD frame buffers). Prints min /
# median / max over 16 calls of each, the marker overhead subtracted.
#   ./secoc_run.sh        B=dir for the build directory (default build/)
set -euo pipefail
cd "$(dirname "$0")"
B=${B:-build}
for t in arm-none-eabi-gcc qemu-system-arm gcc make; do
    command -v "$t" >/dev/null || { echo "secoc_run.sh: $t missing" >&2; exit 125; }
done
make -s B="$B" "$B/secoc_fw.elf" "$B/insncount.so"
sym() { arm-none-eabi-nm "$B/secoc_fw.elf" | awk -v s="$1" '$3 == s { print "0x" $1 }'; }
start=$(sym fw_bench_begin) end=$(sym fw_bench_end)
timeout 60 qemu-system-arm -M mps2-an386 -display none -monitor none -serial none \
    -chardev stdio,id=sh0 -semihosting-config enable=on,target=native,chardev=sh0 \
    -kernel "$B/secoc_fw.elf" -plugin "$B/insncount.so,start=$start,end=$end" \
    -d plugin -D "$B/secoc_plugin.log" </dev/null >"$B/secoc_out.txt"
grep -q '^done$' "$B/secoc_out.txt" || { echo "secoc_run.sh: the firmware did not print done" >&2; cat "$B/secoc_out.txt"; exit 1; }
grep '^frame ' "$B/secoc_out.txt"
mapfile -t w < <(sed -n 's/^window [0-9]*: //p' "$B/secoc_plugin.log")
i=0 calib=0
while read -r _ name count; do
    vals=("${w[@]:$i:$count}")
    i=$((i + count))
    if [ "$name" = calib ]; then calib=${vals[0]}; continue; fi
    printf '%s\n' "${vals[@]}" | awk -v c="$calib" '{ print $1 - c }' | sort -n | awk -v name="$name" '
        { v[NR] = $1 }
        END { printf "insns %s min %d median %d max %d (n %d)\n", name, v[1], v[int((NR + 1) / 2)], v[NR], NR }'
done < <(grep '^bench ' "$B/secoc_out.txt")
