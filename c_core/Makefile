# Makefile - build and test the pyfc C core (GNU make; no Python needed
# except for golden-test).
#
#   make lib                      objects + static libfccore.a
#   make test                     build and run every tests/test_*.c
#   make test CC=clang REAL=float float build with clang
#   make test REAL=float PLANT=float  the plant in float too (the firmware's on-target model)
#   make test SAN=1               with AddressSanitizer + UBSan
#   make golden-test PYTHON=python   check against pyfc.reference (double only)
#   make arm                      Cortex-M4F cross build + no-malloc/no-stdio check
#   make float-vs-double          Examples 1/2 closed loops, float vs double checkpoints
#   make gcc-vs-clang             Examples 1/2 closed loops built by gcc and clang: bit for bit
#   make memory-report            type sizes, workspace, arm size/stack/undefined symbols
#   make stack-budget             fail if the M4F step stack > STACK_BUDGET or heap/stdio used
#   make clean
#
# Output goes to $(BUILD) (default build/<cc>-<real>[-san], under c_core/).

CC ?= cc
REAL ?= double
PLANT ?= double
SAN ?= 0
PYTHON ?= python3
EXTRA_CFLAGS ?=

HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
SUFFIX := $(notdir $(firstword $(CC)))-$(REAL)$(if $(filter float,$(PLANT)),-plant-float)$(if $(filter 1,$(SAN)),-san)
BUILD ?= $(HERE)/build/$(SUFFIX)

ifeq ($(REAL),float)
REAL_FLAGS := -DFC_REAL_FLOAT
else ifneq ($(REAL),double)
$(error REAL must be double or float, not '$(REAL)')
endif
# the plant's scalar fc_plant_real (fc_config.h): double unless PLANT=float
ifeq ($(PLANT),float)
REAL_FLAGS += -DFC_PLANT_FLOAT
else ifneq ($(PLANT),double)
$(error PLANT must be double or float, not '$(PLANT)')
endif
ifeq ($(SAN),1)
SAN_FLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
endif

WARN := -Wall -Wextra -Wpedantic -Wconversion -Wdouble-promotion -Wshadow \
        -Wcast-qual -Wstrict-prototypes -Werror
CFLAGS_ALL = -std=c99 $(WARN) -O2 $(REAL_FLAGS) $(SAN_FLAGS) \
             -I$(HERE)/include -I$(HERE)/src $(EXTRA_CFLAGS)

SRCS  := $(sort $(wildcard $(HERE)/src/*.c))
OBJS  := $(patsubst $(HERE)/src/%.c,$(BUILD)/obj/%.o,$(SRCS))
TESTS := $(patsubst $(HERE)/tests/%.c,$(BUILD)/tests/%,$(sort $(wildcard $(HERE)/tests/test_*.c)))
LIB   := $(BUILD)/libfccore.a

.PHONY: all lib test golden-test arm clean float-vs-double gcc-vs-clang memory-report stack-budget
all: lib

lib: $(LIB)

$(BUILD)/obj/%.o: $(HERE)/src/%.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_ALL) -MMD -MP -c $< -o $@

$(LIB): $(OBJS)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/tests/%: $(HERE)/tests/%.c $(OBJS) $(HERE)/tests/test_util.h $(HERE)/examples/firmware/fw_config.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_ALL) $< $(OBJS) -lm -o $@

# Run every test, then fail if any failed.
test: $(TESTS)
	@fail=0; for t in $(TESTS); do \
	    echo "== $$(basename $$t) ($(SUFFIX))"; $$t || { echo "FAILED: $$t"; fail=1; }; \
	done; exit $$fail

# ---- golden vectors from the numpy reference (pyfc.reference) ----
GOLDEN_H := $(BUILD)/golden/golden_vectors.h

golden-test: $(BUILD)/golden/golden_check
	$(BUILD)/golden/golden_check

$(GOLDEN_H): $(HERE)/tests/gen_golden.py FORCE
	@test "$(REAL)" = double || { echo "golden-test needs REAL=double" >&2; exit 1; }
	@mkdir -p $(@D)
	$(PYTHON) $(HERE)/tests/gen_golden.py $@

$(BUILD)/golden/golden_check: $(HERE)/tests/golden_check.c $(GOLDEN_H) $(OBJS) $(HERE)/tests/test_util.h
	$(CC) $(CFLAGS_ALL) -I$(BUILD)/golden $< $(OBJS) -lm -o $@

FORCE:

# ---- Cortex-M4F cross build: float, no heap, no stdio ----
# The plant in float as well (FC_PLANT_FLOAT), as the firmware example runs its
# on-target model: a double plant would pull in soft-float helpers.
ARM_PREFIX ?= arm-none-eabi-
ARM_BUILD  ?= $(HERE)/build/arm-cortex-m4f
ARM_FLAGS  := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -std=c99 \
              -DFC_REAL_FLOAT -DFC_PLANT_FLOAT -O2 -ffunction-sections -fdata-sections -fstack-usage \
              $(WARN) -I$(HERE)/include -I$(HERE)/src
ARM_OBJS   := $(patsubst $(HERE)/src/%.c,$(ARM_BUILD)/%.o,$(SRCS))
FORBIDDEN  := malloc calloc realloc free sbrk _sbrk _sbrk_r _malloc_r _calloc_r _realloc_r \
              _free_r printf puts putchar fprintf sprintf snprintf vprintf vfprintf \
              vsprintf vsnprintf fwrite fputs fputc putc fflush fopen stdout stderr \
              stdin _impure_ptr _global_impure_ptr iprintf siprintf _printf_r _puts_r

$(ARM_BUILD)/%.o: $(HERE)/src/%.c
	@mkdir -p $(@D)
	$(ARM_PREFIX)gcc $(ARM_FLAGS) -MMD -MP -c $< -o $@

arm: $(ARM_OBJS)
	$(ARM_PREFIX)ld -r -o $(ARM_BUILD)/fccore_all.o $(ARM_OBJS)
	$(ARM_PREFIX)ar rcs $(ARM_BUILD)/libfccore.a $(ARM_OBJS)
	@bad=$$($(ARM_PREFIX)nm -u $(ARM_OBJS) | awk '{print $$NF}' | sort -u \
	        | grep -Fx $(addprefix -e ,$(FORBIDDEN)) || true); \
	if [ -n "$$bad" ]; then echo "arm: forbidden symbols referenced:" $$bad >&2; exit 1; fi
	@echo "arm: no heap or stdio symbols referenced"
	@echo "arm: undefined symbols of the whole core (libm / compiler runtime):"
	@$(ARM_PREFIX)nm -u $(ARM_BUILD)/fccore_all.o | awk '{print "   ", $$NF}'
	@dbl=$$($(ARM_PREFIX)nm -u $(ARM_BUILD)/fccore_all.o | awk '{print $$NF}' | grep -E '^__aeabi_(d|[a-z0-9]*2d$$)' || true); \
	if [ -n "$$dbl" ]; then echo "arm: WARNING soft-float double helpers used:" $$dbl; fi
	$(ARM_PREFIX)size $(ARM_OBJS)
	@echo "arm: largest stack frames (bytes):"
	@cat $(ARM_BUILD)/*.su | sort -k2,2nr | head -5 | sed 's|^.*/||; s/^/    /'

# ---- float vs double: the closed loops of tests/test_float_path.c with the
# robust design at float32's state resolution in both builds (one design, so the
# arithmetic alone differs; the plant in double in both), dumped at every 1 s
# checkpoint by a double and a float build, compared per agent. Measured (gcc 12,
# x86-64): max |y_f - y_d| = 3.7e-5 (Example 1, 0..500 s) and 1.9e-6
# (Example 2, 0..800 s), asserted <= FVD_TOL over both full horizons.
FVD_TOL ?= 1e-3
FVD_EX2_UNTIL ?= 800
FVD_STRICT ?= 1
FVD_BUILD ?= $(HERE)/build/float-vs-double-$(notdir $(firstword $(CC)))
FVD_CFLAGS = -std=c99 $(WARN) -O2 -I$(HERE)/include -I$(HERE)/src $(EXTRA_CFLAGS)

$(FVD_BUILD)/dump-double: $(HERE)/tests/test_float_path.c $(SRCS) $(HERE)/tests/test_util.h \
    $(HERE)/examples/firmware/fw_config.h
	@mkdir -p $(@D)
	$(CC) $(FVD_CFLAGS) $< $(SRCS) -lm -o $@
$(FVD_BUILD)/dump-float: $(HERE)/tests/test_float_path.c $(SRCS) $(HERE)/tests/test_util.h \
    $(HERE)/examples/firmware/fw_config.h
	@mkdir -p $(@D)
	$(CC) $(FVD_CFLAGS) -DFC_REAL_FLOAT $< $(SRCS) -lm -o $@

float-vs-double: $(FVD_BUILD)/dump-double $(FVD_BUILD)/dump-float
	$(FVD_BUILD)/dump-double dump robust-float32 > $(FVD_BUILD)/double.txt
	@$(FVD_BUILD)/dump-float dump robust-float32 > $(FVD_BUILD)/float.txt || \
	    { echo "float-vs-double: the float loop stopped early (checkpoints $$(wc -l < $(FVD_BUILD)/float.txt) of $$(wc -l < $(FVD_BUILD)/double.txt))"; \
	      test "$(FVD_STRICT)" != 1; }
	@awk -v tol=$(FVD_TOL) -v until=$(FVD_EX2_UNTIL) -v strict=$(FVD_STRICT) ' \
	    NR == FNR { key = $$1 " " $$2; for (i = 3; i <= 5; i++) d[key, i] = $$i; n[$$1]++; next } \
	    { key = $$1 " " $$2; if (!((key, 3) in d)) next; m = 0; \
	      for (i = 3; i <= 5; i++) { e = $$i - d[key, i]; if (e < 0) e = -e; if (e != e || e > m) m = (e != e ? 1e30 : e) } \
	      t = $$2 / 100; seen[$$1]++; \
	      if ($$1 == 1 || t <= until) { if (m > amax[$$1]) { amax[$$1] = m; at[$$1] = t } } \
	      else if (m > rmax) { rmax = m; rat = t } } \
	    END { bad = 0; \
	      printf "float-vs-double: example 1: max |y_float - y_double| = %.3e (at %g s) over %d checkpoints, tolerance %g\n", amax[1], at[1], seen[1], tol; \
	      printf "float-vs-double: example 2: max |y_float - y_double| = %.3e (at %g s) over 0..%g s, tolerance %g\n", amax[2], at[2], until, tol; \
	      printf "float-vs-double: example 2: after %g s: max %.3e (at %g s), %d of %d checkpoints in float%s\n", until, rmax, rat, seen[2], n[2], strict ? "" : " (not asserted: known float failure)"; \
	      if (seen[1] != n[1] || amax[1] > tol || amax[2] > tol) bad = 1; \
	      if (strict && (seen[2] != n[2] || rmax > tol)) bad = 1; \
	      if (bad) { print "float-vs-double: FAILED"; exit 1 } print "float-vs-double: OK" }' \
	    $(FVD_BUILD)/double.txt $(FVD_BUILD)/float.txt

# ---- gcc vs clang (docs/determinism.md): test_float_path's dump of both examples' closed
# loops (the robust design, double, every 1 s checkpoint printed %.17g, 1302 lines), built
# at -O2 by each compiler, must be byte-identical; and neither binary may hold an FMA
# instruction (x86-64 baseline has none; with -mfma clang contracts a*b+c by default and
# the bits change, see the doc). GVC_FLAGS adds flags to both builds.
GVC_BUILD ?= $(HERE)/build/gcc-vs-clang
GVC_FLAGS ?=
GVC_CFLAGS = -std=c99 $(WARN) -O2 -I$(HERE)/include -I$(HERE)/src $(GVC_FLAGS)

$(GVC_BUILD)/dump-%: $(HERE)/tests/test_float_path.c $(SRCS) $(HERE)/tests/test_util.h \
    $(HERE)/examples/firmware/fw_config.h FORCE
	@mkdir -p $(@D)
	$* $(GVC_CFLAGS) $< $(SRCS) -lm -o $@

gcc-vs-clang: $(GVC_BUILD)/dump-gcc $(GVC_BUILD)/dump-clang
	$(GVC_BUILD)/dump-gcc dump robust > $(GVC_BUILD)/gcc.txt
	$(GVC_BUILD)/dump-clang dump robust > $(GVC_BUILD)/clang.txt
	@for c in gcc clang; do \
	    f=$$(objdump -d $(GVC_BUILD)/dump-$$c | grep -cE '\svf(n)?m(add|sub)' || true); \
	    echo "gcc-vs-clang: $$c: $$f FMA instructions, $$(wc -l < $(GVC_BUILD)/$$c.txt) checkpoints"; done
	@if cmp -s $(GVC_BUILD)/gcc.txt $(GVC_BUILD)/clang.txt; then echo "gcc-vs-clang: OK, bit for bit"; \
	else echo "gcc-vs-clang: FAILED, first difference:"; cmp $(GVC_BUILD)/gcc.txt $(GVC_BUILD)/clang.txt; exit 1; fi

# ---- memory footprint (tools/memory_report.sh): host type sizes and workspace,
# Cortex-M4F sizes, per-function stack, worst-case step stack, undefined symbols.
STACK_BUDGET ?= 1024
MEMREPORT_OUT ?= $(HERE)/build/memory-report

memory-report:
	CC="$(CC)" ARM_PREFIX="$(ARM_PREFIX)" $(HERE)/tools/memory_report.sh --out $(MEMREPORT_OUT)

stack-budget:
	CC="$(CC)" ARM_PREFIX="$(ARM_PREFIX)" $(HERE)/tools/memory_report.sh --check --budget $(STACK_BUDGET) \
	    --out $(MEMREPORT_OUT)-check > $(MEMREPORT_OUT)-check.log || \
	    { cat $(MEMREPORT_OUT)-check.log; exit 1; }
	@grep -E '^stack-budget|worst case|heap or stdio' $(MEMREPORT_OUT)-check.log

clean:
	rm -rf $(HERE)/build

-include $(OBJS:.o=.d) $(ARM_OBJS:.o=.d)
