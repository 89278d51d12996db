# Makefile - the core's libFuzzer targets, under ASan and UBSan (clang; host only).
#
#   make                        build every target into $(BUILD)
#   make run T=fuzz_can SECONDS=30   fuzz one target from its seed corpus
#   make smoke SECONDS=30       every target for SECONDS each (what .ci/run does)
#
# The seed corpora (corpus/<target>/) are in the repository; a run writes what it
# finds new to $(BUILD)/corpus/<target>/, never into the repository's corpus, and a
# failing input to $(BUILD)/crash-*.

CC := clang
HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
CORE := $(abspath $(HERE)/..)
BUILD ?= $(CORE)/build/fuzz
SECONDS ?= 30
FLAGS := -std=c99 -g -O1 -Wall -Wextra -Werror -fsanitize=fuzzer,address,undefined \
         -fno-sanitize-recover=all -fno-omit-frame-pointer -I$(CORE)/include -I$(CORE)/src
SRCS := $(sort $(wildcard $(CORE)/src/*.c))
TARGETS := fuzz_can fuzz_agent_init fuzz_agent_step fuzz_quantizer fuzz_fuzzy fuzz_secoc

.PHONY: all run smoke clean
all: $(addprefix $(BUILD)/,$(TARGETS))

$(BUILD)/%: $(HERE)/%.c $(HERE)/*.h $(SRCS) $(wildcard $(CORE)/include/pyfc/*.h)
	@mkdir -p $(@D)
	$(CC) $(FLAGS) -o $@ $< $(SRCS) -lm

# -max_total_time bounds the run; -timeout flags a single input that takes > 10 s (a hang)
run: $(BUILD)/$(T)
	@mkdir -p $(BUILD)/corpus/$(T)
	cd $(BUILD) && ./$(T) -max_total_time=$(SECONDS) -timeout=10 -print_final_stats=1 \
	    corpus/$(T) $(wildcard $(HERE)/corpus/$(T))

smoke: all
	@set -e; for t in $(TARGETS); do $(MAKE) --no-print-directory run T=$$t SECONDS=$(SECONDS); done

clean:
	rm -rf $(BUILD)
