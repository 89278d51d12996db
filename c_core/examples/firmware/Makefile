# Makefile - the pyfc firmware example: Example 1 agent 1 on a Cortex-M4F,
# run under qemu-system-arm -M mps2-an386 (see run.sh, docs/firmware.md).
#
#   make            host tool, generated vectors, firmware, TCG plugin, host bench
#   make clean
# Everything is built in $(B) (default build/, not committed).
CORE  := ../..
B     ?= build
TICKS ?= 2000

CAPS  := -DFC_MAX_ORDER=3 -DFC_MAX_NEIGHBOURS=4 -DFC_MAX_RULES=5 -DFC_QUANT_MAX_LEVELS=64 \
         -DFC_CAN_MAX_DATA=8
WARN  := -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Werror
INC   := -I$(CORE)/include -I$(CORE)/src -I. -I$(B)
SRCS  := $(sort $(wildcard $(CORE)/src/*.c))
# every object and program depends on every header: the core is small, and a stale
# object (an inline function moved into a header) must not survive a pull
HDRS  := $(wildcard $(CORE)/src/*.h $(CORE)/include/pyfc/*.h)

# ---- target: Cortex-M4F, float, static memory ----
# The plant model runs on the target too, in the FPU's single precision
# (-DFC_PLANT_FLOAT; fc_plant_real is double by default, fc_config.h). The host
# tools that reproduce the target bit for bit use the same flag.
ARM_CC   := arm-none-eabi-gcc
ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
FW_DEFS ?=
FW_CFLAGS := $(ARCH) -std=c99 -O2 -DFC_REAL_FLOAT -DFC_PLANT_FLOAT $(CAPS) $(WARN) $(FW_DEFS) \
             -ffunction-sections -fdata-sections -fstack-usage -g $(INC)
FW_LDFLAGS := $(ARCH) -nostartfiles -T link.ld -Wl,--gc-sections -Wl,-Map=$(B)/fw.map --specs=nano.specs
FW_OBJS  := $(patsubst $(CORE)/src/%.c,$(B)/arm/%.o,$(SRCS)) $(B)/arm/main.o $(B)/arm/fw_startup.o

# ---- host: the same sources, float (vectors) and double/float (callgrind bench) ----
HOST_CFLAGS := -std=c99 -O2 $(CAPS) $(WARN) $(INC)

.PHONY: all clean
all: $(B)/fw.elf $(B)/insncount.so $(B)/host_vectors $(B)/host_bench_float $(B)/host_bench_double

$(B)/host_vectors: host_vectors.c fw_config.h $(SRCS) $(HDRS)
	@mkdir -p $(@D)
	gcc $(HOST_CFLAGS) -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -o $@ host_vectors.c $(SRCS) -lm

$(B)/fw_vectors.h: $(B)/host_vectors
	$(B)/host_vectors gen $@ $(TICKS)

$(B)/arm/%.o: $(CORE)/src/%.c $(HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(FW_CFLAGS) -c $< -o $@

$(B)/arm/main.o: main.c fw_config.h fw_startup.h $(B)/fw_vectors.h $(HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(FW_CFLAGS) -c $< -o $@

$(B)/arm/fw_startup.o: fw_startup.c fw_startup.h
	@mkdir -p $(@D)
	$(ARM_CC) $(FW_CFLAGS) -c $< -o $@

$(B)/fw.elf: $(FW_OBJS) link.ld
	$(ARM_CC) $(FW_LDFLAGS) $(FW_OBJS) -lm -o $@

# secoc_run.sh: the authenticated frames' cost, with CAN FD frame buffers (64 bytes)
SECOC_CFLAGS := $(ARCH) -std=c99 -O2 -DFC_REAL_FLOAT -DFC_PLANT_FLOAT $(WARN) -ffunction-sections \
                -fdata-sections -I$(CORE)/include -I$(CORE)/src
$(B)/secoc_fw.elf: secoc_fw.c fw_startup.c fw_startup.h $(SRCS) $(HDRS) link.ld
	@mkdir -p $(@D)
	$(ARM_CC) $(SECOC_CFLAGS) -nostartfiles -T link.ld -Wl,--gc-sections --specs=nano.specs \
	    -o $@ secoc_fw.c fw_startup.c $(SRCS) -lm

# ---- processor-in-the-loop (docs/pil.md): `pyfc pil` writes $(B)/fw_pil_config.h from a
# scenario and builds $(B)/fw_pil.elf. The core's default capacities and FC_CAN_MAX_DATA, as
# pyfc._core_f32 is built, so that the generated fc_agent_config is the host's field for field.
PIL_CFLAGS := $(ARCH) -std=c99 -O2 -DFC_REAL_FLOAT $(WARN) $(FW_DEFS) -ffunction-sections -fdata-sections \
              -fstack-usage -g -I$(CORE)/include -I$(CORE)/src -I. -I$(B)
PIL_APP  := pil_main fw_startup fw_port_slcan fw_slcan fw_uart
PIL_OBJS := $(patsubst $(CORE)/src/%.c,$(B)/pil/%.o,$(SRCS)) $(PIL_APP:%=$(B)/pil/%.o)
$(B)/pil/%.o: $(CORE)/src/%.c $(HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(PIL_CFLAGS) -c $< -o $@
$(B)/pil/%.o: %.c $(B)/fw_pil_config.h fw_port.h fw_slcan.h fw_uart.h fw_startup.h $(HDRS)
	@mkdir -p $(@D)
	$(ARM_CC) $(PIL_CFLAGS) -c $< -o $@
# no heap, no stdio: the PIL program's own objects reference none (libm's errno aside, docs/firmware.md)
PIL_FORBIDDEN := malloc calloc realloc free sbrk _sbrk _malloc_r _free_r printf puts putchar fprintf sprintf \
                 snprintf fwrite fputs fputc fflush fopen stdout stderr stdin iprintf
$(B)/fw_pil.elf: $(PIL_OBJS) link.ld
	@bad=$$(arm-none-eabi-nm -u $(PIL_OBJS) | awk '{print $$NF}' | sort -u | grep -Fx $(addprefix -e ,$(PIL_FORBIDDEN)) || true); \
	if [ -n "$$bad" ]; then echo "fw_pil: forbidden symbols referenced:" $$bad >&2; exit 1; fi
	$(ARM_CC) $(FW_LDFLAGS:$(B)/fw.map=$(B)/fw_pil.map) $(PIL_OBJS) -lm -o $@

# the slcan port's protocol code on the host (tests/test_pil.py drives it with python-can's slcan)
$(B)/slcan_host: slcan_host.c fw_slcan.c fw_slcan.h $(HDRS)
	@mkdir -p $(@D)
	gcc -std=c99 -O2 $(WARN) -I$(CORE)/include -I. -o $@ slcan_host.c fw_slcan.c

$(B)/insncount.so: insncount.c
	@mkdir -p $(@D)
	gcc -O2 -shared -fPIC -fvisibility=hidden -Wall -Wextra -o $@ $<

$(B)/host_bench_float: host_bench.c fw_config.h $(SRCS) $(HDRS)
	@mkdir -p $(@D)
	gcc $(HOST_CFLAGS) -g -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -o $@ host_bench.c $(SRCS) -lm
$(B)/host_bench_double: host_bench.c fw_config.h $(SRCS) $(HDRS)
	@mkdir -p $(@D)
	gcc $(HOST_CFLAGS) -g -o $@ host_bench.c $(SRCS) -lm
# the default capacities (FC_MAX_ORDER 4): n4, order4-ring's agent
$(B)/host_bench_default_double: host_bench.c fw_config.h $(SRCS) $(HDRS)
	@mkdir -p $(@D)
	gcc $(filter-out $(CAPS),$(HOST_CFLAGS)) -g -o $@ host_bench.c $(SRCS) -lm
$(B)/host_bench_default_float: host_bench.c fw_config.h $(SRCS) $(HDRS)
	@mkdir -p $(@D)
	gcc $(filter-out $(CAPS),$(HOST_CFLAGS)) -g -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -o $@ host_bench.c $(SRCS) -lm

clean:
	rm -rf $(B)
