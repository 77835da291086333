# SPDX-License-Identifier: GPL-3.0-or-later
# flexarm - top-level build.  `make` builds build/flexarm-run and build/libflexarm.a;
# `make demo`, `make check`, `make bench`, `make install PREFIX=...`, `make firmware`.
# New sources are picked up by wildcard: src/*.c and firmware/common/*.c go into the
# host library, cli/*.c into the CLI, each tests/test_*.c is its own Check program.

PREFIX    ?= /usr/local
DESTDIR   ?=
CC        ?= cc
BUILD     ?= build
PKG_CONFIG ?= pkg-config

WARN      := -std=c99 -Wall -Wextra -pedantic -Wshadow -Wstrict-prototypes
OPT       ?= -O2 -g
CPPFLAGS  += -Iinclude -Isrc -Ifirmware/common -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE
CFLAGS    ?=
CFLAGS    += $(WARN) $(OPT)

DEPS_PKGS := gsl
GSL_LIBS  = $(shell $(PKG_CONFIG) --libs gsl 2>/dev/null || echo -lgsl -lgslcblas)
CHECK_CFLAGS = $(shell $(PKG_CONFIG) --cflags check 2>/dev/null)
CHECK_LIBS   = $(shell $(PKG_CONFIG) --libs check 2>/dev/null || echo -lcheck -lsubunit -lrt -lpthread -lm)
LDLIBS    = $(GSL_LIBS) -lutil -lm

LIB_SRC   := $(sort $(wildcard src/*/*.c) $(wildcard firmware/common/*.c))
LIB_OBJ   := $(patsubst %.c,$(BUILD)/obj/%.o,$(LIB_SRC))
CLI_SRC   := $(sort $(wildcard cli/*.c))
CLI_OBJ   := $(patsubst %.c,$(BUILD)/obj/%.o,$(CLI_SRC))
TEST_SRC  := $(sort $(wildcard tests/test_*.c))
TEST_BIN  := $(patsubst tests/%.c,$(BUILD)/tests/%,$(TEST_SRC))
TEST_SUPPORT_SRC := $(sort $(wildcard tests/support_*.c))
TEST_SUPPORT_OBJ := $(patsubst %.c,$(BUILD)/obj/%.o,$(TEST_SUPPORT_SRC))
BENCH_SRC := $(sort $(wildcard bench/bench_*.c))
BENCH_BIN := $(patsubst bench/%.c,$(BUILD)/bench/%,$(BENCH_SRC))
HEADERS   := $(sort $(wildcard include/flexarm/*.h))

LIB       := $(BUILD)/libflexarm.a
CLI       := $(BUILD)/flexarm-run

.SECONDARY:

.PHONY: all deps demo check check-sanitize check-headers check-layers fuzz fuzz-build fuzz-lib bench bench-rig install uninstall clean firmware reproduce \
        check-firmware bench-firmware check-fresh

all: $(CLI) $(LIB)

# Installs missing system packages only when something is missing (see the script).
deps:
	@scripts/install-deps --if-missing

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(EXTRA_CFLAGS) -MMD -MP -c $< -o $@

$(BUILD)/obj/tests/%.o: tests/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CHECK_CFLAGS) $(CFLAGS) $(EXTRA_CFLAGS) -MMD -MP -c $< -o $@

$(LIB): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

$(CLI): $(CLI_OBJ) $(LIB)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(CLI_OBJ) $(LIB) $(LDLIBS)

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(TEST_SUPPORT_OBJ) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $< $(TEST_SUPPORT_OBJ) $(LIB) $(CHECK_LIBS) $(LDLIBS)

$(BUILD)/bench/%: bench/%.c $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(WARN) -O2 -g -o $@ $< $(LIB) $(LDLIBS)

-include $(LIB_OBJ:.o=.d) $(CLI_OBJ:.o=.d) $(patsubst %.c,$(BUILD)/obj/%.d,$(TEST_SRC) $(TEST_SUPPORT_SRC))

demo: deps
	@$(MAKE) --no-print-directory all
	@scripts/demo

# The test suite: every Check program, then the header variant builds and CLI tests.
check: deps
	@$(MAKE) --no-print-directory all $(TEST_BIN) $(BUILD)/tests/emit_plant $(BUILD)/tests/fil_watchdog $(BUILD)/tests/fil_proxy
	@scripts/run-tests $(TEST_BIN)

# The Check programs and the CLI tests again under AddressSanitizer and UndefinedBehaviorSanitizer.
SAN_BUILD ?= build-sanitize
SAN_OPT   := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
check-sanitize: deps
	@$(MAKE) --no-print-directory all
	@$(MAKE) --no-print-directory BUILD=$(SAN_BUILD) OPT="$(SAN_OPT)" \
	    $(patsubst $(BUILD)/%,$(SAN_BUILD)/%,$(TEST_BIN)) $(SAN_BUILD)/flexarm-run
	@ASAN_OPTIONS=detect_leaks=1 FLEXARM_RUN=$(SAN_BUILD)/flexarm-run scripts/run-tests --no-extra \
	    $(patsubst $(BUILD)/%,$(SAN_BUILD)/%,$(TEST_BIN))
	@echo "== tests/cli/run-cli-tests (sanitizer build)"
	@ASAN_OPTIONS=detect_leaks=1 BUILD=$(SAN_BUILD) OPT="$(SAN_OPT)" SAN_LDFLAGS="-fsanitize=address,undefined" tests/cli/run-cli-tests

# Fuzzing (tests/fuzz): libFuzzer harnesses built with clang, AddressSanitizer and UBSan.
# `make fuzz FUZZ_SECONDS=N` runs each for N seconds on a copy of its committed seed corpus;
# `make check` runs each for FUZZ_SMOKE_SECONDS when clang's fuzzer runtime is present.
FUZZ_CC       ?= clang
FUZZ_BUILD    ?= build-fuzz
FUZZ_SECONDS  ?= 60
FUZZ_SAN      := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_SRC      := $(sort $(wildcard tests/fuzz/fuzz_*.c))
FUZZ_BIN      := $(patsubst tests/fuzz/%.c,$(FUZZ_BUILD)/%,$(FUZZ_SRC))

fuzz-lib:
	@$(MAKE) --no-print-directory BUILD=$(FUZZ_BUILD)/lib CC=$(FUZZ_CC) OPT="-O1 -g -fsanitize=fuzzer-no-link $(FUZZ_SAN)" \
	    $(FUZZ_BUILD)/lib/libflexarm.a

$(FUZZ_BUILD)/fuzz_%: tests/fuzz/fuzz_%.c fuzz-lib
	$(FUZZ_CC) $(CPPFLAGS) $(WARN) -O1 -g -fsanitize=fuzzer $(FUZZ_SAN) -o $@ $< $(FUZZ_BUILD)/lib/libflexarm.a $(LDLIBS)

fuzz-build: $(FUZZ_BIN)

fuzz:
	@scripts/run-fuzz $(FUZZ_SECONDS) $(FUZZ_BIN)

check-headers:
	@scripts/check-headers

# The folders of src/ include each other without a cycle (docs/architecture.md); make check runs it.
check-layers:
	@scripts/check-layers

# README's two commands on a minimal Debian root (root, mmdebstrap, minutes; not part of check)
check-fresh:
	@scripts/check-fresh

bench: deps
	@$(MAKE) --no-print-directory all $(BENCH_BIN)
	@scripts/run-bench $(BENCH_BIN)

bench-rig: deps all
	@scripts/bench-rig

reproduce: deps all
	@scripts/reproduce

# make firmware [BOARD=stm32f405] [HAL=sim] [CONFIG=data/x.ini]: with CONFIG, the rig's inner
# loop (and, for HAL=sim, the simulated arm) comes from that config
BOARD ?= stm32f405
FW_DIR = $(BUILD)/firmware
firmware:
ifneq ($(CONFIG),)
	@$(MAKE) --no-print-directory all $(if $(HAL),$(BUILD)/tests/emit_plant)
	@mkdir -p $(FW_DIR)
	$(CLI) design $(CONFIG) --emit-header $(FW_DIR)/controllers.h --quiet
	$(if $(HAL),$(BUILD)/tests/emit_plant $(CONFIG) $(FW_DIR)/plant.h)
	@rm -rf $(FW_DIR)/obj
	@$(MAKE) --no-print-directory -C firmware FW_BOARD=$(BOARD) FW_BUILD=$(abspath $(FW_DIR)) \
	    FW_CONTROLLERS=$(abspath $(FW_DIR)/controllers.h) $(if $(HAL),FW_SIM_PLANT=$(abspath $(FW_DIR)/plant.h))
else
	@rm -rf $(FW_DIR)/obj
	@$(MAKE) --no-print-directory -C firmware FW_BOARD=$(BOARD) FW_BUILD=$(abspath $(FW_DIR))
endif

$(BUILD)/tests/emit_plant $(BUILD)/tests/fil_watchdog $(BUILD)/tests/fil_proxy: $(BUILD)/tests/%: tests/firmware/%.c $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(WARN) -O2 -g -o $@ $< $(LIB) $(LDLIBS)

# Firmware in the loop: the STM32F405 image with the sim HAL under qemu-system-arm
# (skipped with a reason when qemu-system-arm or arm-none-eabi-gcc is missing)
check-firmware: deps
	@$(MAKE) --no-print-directory all $(BUILD)/tests/emit_plant $(BUILD)/tests/fil_watchdog $(BUILD)/tests/fil_proxy
	@scripts/check-firmware

# Instruction counts per call on the emulated Cortex-M4F (in-tree QEMU TCG plugin)
bench-firmware: deps all
	@scripts/bench-firmware

# make install: the MIT header library (include/flexarm, flexarm.pc) and, separately named, the
# GPL host library that links GSL (libflexarm-host.a, its headers under
# include/flexarm-host/, flexarm-host.pc); the CLI, plot-trace and its gnuplot script, the man
# page, the docs it cites, the licences and bash completion.  make uninstall removes all of it.
VERSION      = $(shell sed -n 's/.*FLEXARM_VERSION_STRING "\(.*\)"/\1/p' include/flexarm/types.h)
HOST_HEADERS := $(sort $(wildcard src/*/*.h))
MAN_DOCS     := $(sort $(shell grep -o 'docs/[a-z0-9_-]*\.md' docs/flexarm-run.1))
DOC_FILES    := README.md CHANGELOG.md LICENSE $(MAN_DOCS)
BINDIR       = $(DESTDIR)$(PREFIX)/bin
INCDIR       = $(DESTDIR)$(PREFIX)/include
LIBDIR       = $(DESTDIR)$(PREFIX)/lib
SHAREDIR     = $(DESTDIR)$(PREFIX)/share/flexarm
DOCDIR       = $(DESTDIR)$(PREFIX)/share/doc/flexarm
COMPDIR      = $(DESTDIR)$(PREFIX)/share/bash-completion/completions

install: all
	install -d $(BINDIR) $(INCDIR)/flexarm $(LIBDIR)/pkgconfig $(DESTDIR)$(PREFIX)/share/man/man1 \
	           $(SHAREDIR)/data $(SHAREDIR)/scripts $(DOCDIR)/LICENSES $(COMPDIR)
	install -m 755 $(CLI) $(BINDIR)/flexarm-run
	install -m 755 scripts/plot-trace $(BINDIR)/flexarm-plot-trace
	install -m 644 scripts/plot.gp scripts/plot-analysis.gp scripts/plot-sweep.gp $(SHAREDIR)/scripts/
	install -m 644 $(HEADERS) $(INCDIR)/flexarm/
	for h in $(HOST_HEADERS); do install -D -m 644 $$h $(INCDIR)/flexarm-host/$${h#src/} || exit 1; done
	install -m 644 $(LIB) $(LIBDIR)/libflexarm-host.a
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' flexarm.pc.in > $(LIBDIR)/pkgconfig/flexarm.pc
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' flexarm-host.pc.in > $(LIBDIR)/pkgconfig/flexarm-host.pc
	install -m 644 docs/flexarm-run.1 $(DESTDIR)$(PREFIX)/share/man/man1/flexarm-run.1
	install -m 644 data/*.ini $(SHAREDIR)/data/
	install -m 644 $(DOC_FILES) $(DOCDIR)/
	install -m 644 LICENSES/*.txt $(DOCDIR)/LICENSES/
	install -m 644 scripts/completion/flexarm-run.bash $(COMPDIR)/flexarm-run
	ln -sf flexarm-run $(COMPDIR)/flexarm-plot-trace

uninstall:
	rm -f $(BINDIR)/flexarm-run $(BINDIR)/flexarm-plot-trace $(LIBDIR)/libflexarm-host.a $(LIBDIR)/libflexarm.a \
	      $(LIBDIR)/pkgconfig/flexarm.pc $(LIBDIR)/pkgconfig/flexarm-host.pc \
	      $(DESTDIR)$(PREFIX)/share/man/man1/flexarm-run.1 $(COMPDIR)/flexarm-run $(COMPDIR)/flexarm-plot-trace
	rm -rf $(INCDIR)/flexarm $(INCDIR)/flexarm-host $(SHAREDIR) $(DOCDIR)

clean:
	rm -rf $(BUILD) build-sanitize $(FUZZ_BUILD) out
