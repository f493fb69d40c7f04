# SPDX-License-Identifier: MIT
# Makefile -- the firmware example for a Cortex-M4F (QEMU mps2-an386).
#
#   make            build $(BUILD)/firmware.elf (runs mdpm for grid_metric.h if missing)
#   make run        run it under qemu-system-arm with semihosting
#   make size       flash and RAM footprint
#
# Variables: MDPM_ROOT (the mdpm source tree: lib/rt and include), MDPM (the
# host tool, to make grid_metric.h), MODEL, METRIC_DIR (where grid_metric.h
# lives), BUILD (output directory), CROSS (toolchain prefix), EXTRA_CFLAGS.

MDPM_ROOT ?= ../..
MDPM ?= $(MDPM_ROOT)/build/tools/mdpm
MODEL ?= $(MDPM_ROOT)/examples/grid.mdp
METRIC_DIR ?= .
BUILD ?= build
CROSS ?= arm-none-eabi-

CC := $(CROSS)gcc
SIZE := $(CROSS)size

ARCH := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# The runtime computes in float unless MDPM_RT_DOUBLE=1 is defined: leave it
# undefined on an FPU with single precision only.
CFLAGS := $(ARCH) -std=c99 -Os -g -ffunction-sections -fdata-sections -ffreestanding \
	-fno-tree-loop-distribute-patterns -Wall -Wextra \
	-I$(MDPM_ROOT)/include -I$(METRIC_DIR) -I. $(EXTRA_CFLAGS)
# No C library at all: the runtime needs none; libgcc only for compiler helpers.
LDFLAGS := $(ARCH) -nostdlib -nostartfiles -T mps2-an386.ld -Wl,--gc-sections \
	-Wl,-Map=$(BUILD)/firmware.map

RT_SRC := $(wildcard $(MDPM_ROOT)/lib/rt/*.c)
RT_OBJ := $(patsubst $(MDPM_ROOT)/lib/rt/%.c,$(BUILD)/rt/%.o,$(RT_SRC))
RT_HDR := $(wildcard $(MDPM_ROOT)/include/mdpm/*.h)
APP_OBJ := $(BUILD)/main.o $(BUILD)/board.o

all: $(BUILD)/firmware.elf

$(BUILD)/firmware.elf: $(APP_OBJ) $(RT_OBJ) mps2-an386.ld
	$(CC) $(LDFLAGS) $(APP_OBJ) $(RT_OBJ) -lgcc -o $@
	$(SIZE) $@

$(BUILD)/main.o: main.c board.h $(METRIC_DIR)/grid_metric.h $(RT_HDR) | $(BUILD)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/board.o: board.c board.h | $(BUILD)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/rt/%.o: $(MDPM_ROOT)/lib/rt/%.c $(RT_HDR) | $(BUILD)
	@mkdir -p $(BUILD)/rt
	$(CC) $(CFLAGS) -c $< -o $@

# The metric: compiled and exported by the host tool.
$(METRIC_DIR)/grid_metric.h: | $(BUILD)
	$(MDPM) compile $(MODEL) -o $(BUILD)/grid.mdpm --precision u16 -q
	$(MDPM) export-c $(BUILD)/grid.mdpm --name grid_metric -o $@

$(BUILD):
	mkdir -p $@

run: $(BUILD)/firmware.elf
	qemu-system-arm -M mps2-an386 -display none -monitor none -serial none -nodefaults \
	  -chardev stdio,id=sh0 -semihosting-config enable=on,target=native,chardev=sh0 \
	  -kernel $<

size: $(BUILD)/firmware.elf
	$(SIZE) -A $< | grep -E '^\.(text|data|bss) '

clean:
	rm -rf $(BUILD)

.PHONY: all run size clean
