# SPDX-License-Identifier: MIT
# firmware/Makefile - cross-build of the rig firmware for a Cortex-M4F.
# `make` (or `make firmware` at the top) builds the STM32F405 board,
# build/firmware/rig-stm32f405.elf and .bin, and prints the flash/RAM use; FW_SIM_PLANT=plant.h
# builds its `sim` HAL variant (rig-stm32f405-sim.elf).  Every board links the shared
# Cortex-M4F start-up (cm4/startup.c) with its own board_vectors.h.  Without
# arm-none-eabi-gcc it says so and succeeds.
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
FW_BOARD  ?= stm32f405
FW_CPPFLAGS := -I$(FW_TOP)/include -Icommon -Icm4 -I$(FW_BOARD)
# FW_CONTROLLERS: a header from `flexarm-run design --emit-header` (the top-level
# `make firmware CONFIG=...` writes one) that supplies the rig's inner loop
# The header sizes the blocks' arrays to the controller (FLEXARM_SOS_MAX ...): -include puts it
# first in every translation unit, so that all of them agree on the struct layouts.
ifneq ($(FW_CONTROLLERS),)
FW_CPPFLAGS += -DFLEXARM_RIG_CONTROLLERS='"$(FW_CONTROLLERS)"' -include $(FW_CONTROLLERS)
endif
FW_NAME   := rig-$(FW_BOARD)
FW_SRC    := common/rig.c cm4/startup.c $(FW_BOARD)/board.c $(FW_BOARD)/main.c
FW_LD     := $(FW_BOARD)/$(FW_BOARD).ld
FW_MEM    := 1 MiB / 128 KiB
ifneq ($(FW_SIM_PLANT),)
FW_CPPFLAGS += -DFLEXARM_SIM_PLANT='"$(FW_SIM_PLANT)"'
FW_SRC    += $(FW_BOARD)/sim_plant.c
FW_NAME   := $(FW_NAME)-sim
endif
FW_LDFLAGS := $(FW_ARCH) -T $(FW_LD) -nostartfiles --specs=nano.specs --specs=nosys.specs \
              -Wl,--gc-sections -Wl,-Map=$(FW_BUILD)/$(FW_NAME).map
FW_OBJ    := $(patsubst %.c,$(FW_BUILD)/obj/%.o,$(FW_SRC))
FW_ELF    := $(FW_BUILD)/$(FW_NAME).elf

.PHONY: all size clean

all:
	@if command -v $(FW_CC) >/dev/null 2>&1; then \
	   $(MAKE) --no-print-directory size; \
	 else \
	   echo "firmware: $(FW_CC) not found; skipping the Cortex-M4F build (install gcc-arm-none-eabi)"; \
	 fi

size: $(FW_ELF) $(FW_BUILD)/$(FW_NAME).bin
	@echo "firmware: $(FW_ELF) (flash = text + data, RAM = data + bss; $(FW_MEM) available)"
	@$(FW_SIZE) $(FW_ELF)

$(FW_BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(FW_CC) $(FW_CPPFLAGS) $(FW_CFLAGS) -MMD -MP -c $< -o $@

$(FW_ELF): $(FW_OBJ) $(FW_LD)
	$(FW_CC) $(FW_LDFLAGS) -o $@ $(FW_OBJ) -lm

$(FW_BUILD)/$(FW_NAME).bin: $(FW_ELF)
	$(FW_OBJCOPY) -O binary $< $@

clean:
	rm -rf $(FW_BUILD)

-include $(FW_OBJ:.o=.d)
