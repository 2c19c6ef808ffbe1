# Plain C build of the engine (no Python): libmirosot.a from csrc/*.c and the
# example program examples/play_frames. `make -C engine_c check` runs the
# example on the committed sample frames and compares with the expected output;
# `make -C engine_c cortex-m` cross-builds for Cortex-M3/M4 (cortex_m/Makefile).
CC ?= gcc
AR ?= ar
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wconversion -Werror
BUILD := build
SRCS := $(wildcard csrc/*.c)
OBJS := $(patsubst csrc/%.c,$(BUILD)/%.o,$(SRCS))
LIB := $(BUILD)/libmirosot.a
EXAMPLE := $(BUILD)/play_frames

.PHONY: all check clean cortex-m
all: $(LIB) $(EXAMPLE)

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/%.o: csrc/%.c $(wildcard csrc/*.h) | $(BUILD)
	$(CC) $(CFLAGS) -iquote csrc -c $< -o $@

$(LIB): $(OBJS)
	$(AR) rcs $@ $^

# The example may use floating point and stdio: it is outside the core.
$(EXAMPLE): examples/play_frames.c $(LIB)
	$(CC) $(CFLAGS) -iquote csrc $< $(LIB) -lm -o $@

check: $(EXAMPLE)
	$(EXAMPLE) data/default.bin examples/sample_frames.txt > $(BUILD)/sample_frames.out
	diff -u examples/sample_frames.expected $(BUILD)/sample_frames.out
	@echo "make check: OK"

# Cortex-M3/M4 cross builds and their checks (cortex_m/Makefile, docs/embedded.md).
cortex-m:
	$(MAKE) -C cortex_m

clean:
	rm -rf $(BUILD)
