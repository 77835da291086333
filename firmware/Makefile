# SPDX-License-Identifier: MIT
# firmware/Makefile - cross-build of the rig firmware for a Cortex-M4F (example board).
# `make` (or `make firmware` at the top) builds build/firmware/rig-m4f.elf and .bin and
# prints the flash/RAM use; without arm-none-eabi-gcc it says so and succeeds.
# Variables are prefixed FW_ so that a top-level `make CC=... CFLAGS=...` does not leak in.

FW_CROSS  ?= arm-none-eabi-
FW_CC     := $(FW_CROSS)gcc
FW_SIZE   := $(FW_CROSS)size
FW_OBJCOPY := $(FW_CROSS)objcopy
FW_TOP    := $(abspath ..)
FW_BUILD  ?= $(FW_TOP)/build/firmware

FW_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
FW_CFLAGS := -std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion -Wshadow \
             -Os -g -ffunction-sections -fdata-sections $(FW_ARCH) -DFLEXARM_REAL_FLOAT $(FW_EXTRA_CFLAGS)
FW_CPPFLAGS := -I$(FW_TOP)/include -Icommon -Im4f
# FW_CONTROLLERS: a header from `flexarm-run design --emit-header` (the top-level
# `make firmware CONFIG=...` writes one) that supplies the rig's inner loop
ifneq ($(FW_CONTROLLERS),)
FW_CPPFLAGS += -DFLEXARM_RIG_CONTROLLERS='"$(FW_CONTROLLERS)"'
endif
FW_LDFLAGS := $(FW_ARCH) -T m4f/m4f.ld -nostartfiles --specs=nano.specs --specs=nosys.specs \
              -Wl,--gc-sections -Wl,-Map=$(FW_BUILD)/rig-m4f.map
FW_SRC    := common/rig.c m4f/startup.c m4f/board.c m4f/main.c
FW_OBJ    := $(patsubst %.c,$(FW_BUILD)/obj/%.o,$(FW_SRC))
FW_ELF    := $(FW_BUILD)/rig-m4f.elf

.PHONY: all size clean

all:
	@if command -v $(FW_CC) >/dev/null 2>&1; then \
	   $(MAKE) --no-print-directory size; \
	 else \
	   echo "firmware: $(FW_CC) not found; skipping the Cortex-M4F build (install gcc-arm-none-eabi)"; \
	 fi

size: $(FW_ELF) $(FW_BUILD)/rig-m4f.bin
	@echo "firmware: $(FW_ELF) (flash = text + data, RAM = data + bss; 256 KiB / 64 KiB available)"
	@$(FW_SIZE) $(FW_ELF)

$(FW_BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(FW_CC) $(FW_CPPFLAGS) $(FW_CFLAGS) -MMD -MP -c $< -o $@

$(FW_ELF): $(FW_OBJ) m4f/m4f.ld
	$(FW_CC) $(FW_LDFLAGS) -o $@ $(FW_OBJ) -lm

$(FW_BUILD)/rig-m4f.bin: $(FW_ELF)
	$(FW_OBJCOPY) -O binary $< $@

clean:
	rm -rf $(FW_BUILD)

-include $(FW_OBJ:.o=.d)
