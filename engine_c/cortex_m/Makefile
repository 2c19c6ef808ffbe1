# Cross builds of the engine and the robot-side radio decoder for Cortex-M, with Debian's
# gcc-arm-none-eabi and libnewlib-arm-none-eabi (docs/embedded.md):
#   make -C engine_c cortex-m      (= make -C engine_c/cortex_m)
#     libmirosot.a and libradio.a for Cortex-M3 (no FPU) and Cortex-M4 (FPv4, hard-float
#     ABI), -Wall -Wextra -Wconversion -Werror; check_build.sh on each: only memset/memcpy-
#     class and integer helper calls out of the libraries, no soft-float call in any link
#     map, no FPU instruction in the engine; the footprint programs at -O2 and -Os.
#   make -C engine_c/cortex_m harness VEC=DIR
#     the QEMU test programs with the golden vectors of DIR (tests/cortex_m/make_vectors.py);
#     engine_c/cortex_m/run.sh does the whole run.
CROSS ?= arm-none-eabi-
CC := $(CROSS)gcc
AR := $(CROSS)ar
SIZE := $(CROSS)size
OPT ?= -O2
ROOT := ../..
CSRC := ../csrc
FW := $(ROOT)/firmware_bridge/firmware
OUT := ../build/cortex_m
VEC ?= $(OUT)/vec

CPU_m3 := -mcpu=cortex-m3 -mthumb -mfloat-abi=soft
CPU_m4 := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
WARN := -std=c99 -Wall -Wextra -Wconversion -Werror
# The engine and the decoder are built without floating-point registers on both cores (as
# the x86 core check does): on the hard-float M4 gcc otherwise moves a 64-bit constant
# through d8 (vldr/vstr in mirosot_engine_reset), an FPU access that faults while the FPU
# is off. The ABI stays hard-float, so the libraries link into an FPU firmware.
CORE_ONLY := -mgeneral-regs-only
CFLAGS := $(WARN) -ffunction-sections -fdata-sections -iquote $(CSRC) -iquote $(FW) -iquote .
LDFLAGS := -T mps2.ld -nostartfiles -Wl,--gc-sections

ENGINE_SRCS := $(wildcard $(CSRC)/*.c)
BSP_SRCS := startup.c semihost.c
HARNESS_SRCS := harness.c run_tables.c run_engine.c run_radio.c sink.c print.c probe.c
HEADERS := $(wildcard $(CSRC)/*.h) $(FW)/radio_decoder.h $(wildcard *.h) Makefile

.PHONY: all libs footprint harness clean
all: libs footprint

# $(1) core (m3, m4), $(2) optimisation (O2, Os)
define core_rules
B_$(1)_$(2) := $(OUT)/$(1)-$(2)
$$(B_$(1)_$(2))/engine/%.o: $(CSRC)/%.c $(HEADERS)
	@mkdir -p $$(@D)
	$(CC) $(CPU_$(1)) -$(2) $(CFLAGS) $(CORE_ONLY) -c $$< -o $$@
$$(B_$(1)_$(2))/%.o: %.c $(HEADERS)
	@mkdir -p $$(@D)
	$(CC) $(CPU_$(1)) -$(2) $(CFLAGS) -c $$< -o $$@
$$(B_$(1)_$(2))/radio_decoder.o: $(FW)/radio_decoder.c $(FW)/radio_decoder.h Makefile
	@mkdir -p $$(@D)
	$(CC) $(CPU_$(1)) -$(2) $(CFLAGS) $(CORE_ONLY) -Wpedantic -c $$< -o $$@
$$(B_$(1)_$(2))/libmirosot.a: $$(patsubst $(CSRC)/%.c,$$(B_$(1)_$(2))/engine/%.o,$(ENGINE_SRCS))
	rm -f $$@ && $(AR) rcs $$@ $$^
$$(B_$(1)_$(2))/libradio.a: $$(B_$(1)_$(2))/radio_decoder.o
	rm -f $$@ && $(AR) rcs $$@ $$^
$$(B_$(1)_$(2))/baseline.elf: $$(B_$(1)_$(2))/baseline.o $$(BSP_$(1)_$(2))
	$(CC) $(CPU_$(1)) $(LDFLAGS) -Wl,-Map=$$@.map $$^ -o $$@
$$(B_$(1)_$(2))/footprint.elf: $$(B_$(1)_$(2))/footprint.o $$(B_$(1)_$(2))/footprint_table.o \
		$$(BSP_$(1)_$(2)) $$(B_$(1)_$(2))/libmirosot.a
	$(CC) $(CPU_$(1)) $(LDFLAGS) -Wl,-Map=$$@.map $$^ -o $$@
$$(B_$(1)_$(2))/footprint_radio.elf: $$(B_$(1)_$(2))/footprint_radio.o $$(BSP_$(1)_$(2)) \
		$$(B_$(1)_$(2))/libradio.a
	$(CC) $(CPU_$(1)) $(LDFLAGS) -Wl,-Map=$$@.map $$^ -o $$@
$$(B_$(1)_$(2))/checked: check_build.sh $$(B_$(1)_$(2))/libmirosot.a $$(B_$(1)_$(2))/libradio.a \
		$$(B_$(1)_$(2))/baseline.elf $$(B_$(1)_$(2))/footprint.elf $$(B_$(1)_$(2))/footprint_radio.elf
	CROSS=$(CROSS) sh check_build.sh $$(B_$(1)_$(2))/libmirosot.a $$(B_$(1)_$(2))/libradio.a \
		-- $$(B_$(1)_$(2))/footprint.elf $$(B_$(1)_$(2))/footprint_radio.elf
	$(SIZE) $$(B_$(1)_$(2))/baseline.elf $$(B_$(1)_$(2))/footprint.elf \
		$$(B_$(1)_$(2))/footprint_radio.elf > $$(B_$(1)_$(2))/sizes.txt
	touch $$@
endef

$(foreach c,m3 m4,$(foreach o,O2 Os,$(eval BSP_$(c)_$(o) := $(patsubst %.c,$(OUT)/$(c)-$(o)/%.o,$(BSP_SRCS)))))
$(foreach c,m3 m4,$(foreach o,O2 Os,$(eval $(call core_rules,$(c),$(o)))))

libs footprint: $(OUT)/m3-O2/checked $(OUT)/m4-O2/checked $(OUT)/m3-Os/checked $(OUT)/m4-Os/checked

# The test programs: -O2, as the x86 build they are compared with.
define harness_rules
$(OUT)/$(1)-O2/vectors.o: vectors.S $(VEC)/vectors.h $(VEC)/team0.bin $(VEC)/team1.bin $(VEC)/team2.bin $(VEC)/team3.bin \
		$(VEC)/frames.bin $(VEC)/mutations.bin $(VEC)/radio.bin
	$(CC) $(CPU_$(1)) -c -Wa,-I$(VEC) $$< -o $$@
$(OUT)/$(1)-O2/harness/%.o: %.c $(HEADERS) $(VEC)/vectors.h
	@mkdir -p $$(@D)
	$(CC) $(CPU_$(1)) -O2 $(CFLAGS) -I $(VEC) -c $$< -o $$@
$(OUT)/$(1)-O2/harness.elf: $(patsubst %.c,$(OUT)/$(1)-O2/harness/%.o,$(HARNESS_SRCS)) \
		$(OUT)/$(1)-O2/vectors.o $$(BSP_$(1)_O2) $(OUT)/$(1)-O2/libmirosot.a \
		$(OUT)/$(1)-O2/libradio.a $(OUT)/$(1)-O2/checked
	$(CC) $(CPU_$(1)) $(LDFLAGS) -Wl,-Map=$$@.map $$(filter-out %/checked,$$^) -o $$@
	CROSS=$(CROSS) sh check_build.sh -- $$@
endef
$(foreach c,m3 m4,$(eval $(call harness_rules,$(c))))

harness: $(OUT)/m3-O2/harness.elf $(OUT)/m4-O2/harness.elf

clean:
	rm -rf $(OUT)
