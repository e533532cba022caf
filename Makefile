# harmonic-compliance: firmware (fixed-point C), ODE simulator, LCM tools.
# `make sim` runs the default scenario, `make test` runs every test.
# Variants by override: `make test SAN=1` (ASan+UBSan, objects in build/san).
# Quiet by default (one `CC file.o` line per step; warnings and errors in full); `V=1` prints
# every command line.

CC      ?= cc
CSTD    ?= -std=c11 -D_POSIX_C_SOURCE=200809L
WARN    ?= -Wall -Wextra -Werror -Wsign-compare -Wdouble-promotion -Wshadow -Wstrict-prototypes -Wvla
OPT     ?= -O2 -g
SAN     ?=
SCENARIO ?= unmodelled
SET     ?=
PY      := .venv/bin/python
V       ?= 0

# $(call say,WHAT,target): the quiet build's line; $(Q) hides the command (V=1: nothing hidden)
ifeq ($(V),1)
Q   :=
say :=
else
Q   := @
say = @printf '  %-7s %s\n' '$(1)' '$(2)'
endif
LCM     := .venv/lcm
LCM_GEN := .venv/bin/lcm-gen

ifeq ($(SAN),1)
B        := build/san
SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
OPT      := -O1 -g
else
B        := build
SANFLAGS :=
endif

CFLAGS  ?= $(CSTD) $(WARN) $(OPT)
CFLAGS  += $(SANFLAGS) -MMD -MP -Ifirmware -Ibuild/gen/c -I$(LCM)/include
LDFLAGS += $(SANFLAGS) -Wl,--as-needed
LCM_LIBS := -L$(abspath $(LCM))/lib -Wl,-rpath,$(abspath $(LCM))/lib -llcm
ODE_LIBS := $(shell pkg-config --libs ode 2>/dev/null || echo -lode)
ODE_CFLAGS := $(shell pkg-config --cflags ode 2>/dev/null)
SODIUM_LIBS := $(shell pkg-config --libs libsodium 2>/dev/null || echo -lsodium)

# --- sources ---------------------------------------------------------------
LCM_SRC   := $(wildcard lcmtypes/*.lcm)
GEN_C     := $(patsubst lcmtypes/%.lcm,build/gen/c/hc_%.c,$(LCM_SRC))
CORE_SRC  := $(filter-out firmware/hal/% firmware/board/%,$(wildcard firmware/*/*.c))
HAL_SRC   := $(wildcard firmware/hal/*.c)
SIM_SRC   := $(filter-out sim/sim_main.c,$(wildcard sim/*.c)) firmware/hal/hal_sign.c
CLI_SRC   := $(wildcard tools/cli/*.c)
CLI_LIB_SRC := $(wildcard tools/cli/lib/*.c)
# the HAL's number parsing, shared with the CLIs (firmware/hal/hal_num.h)
CLI_HAL_SRC := firmware/hal/hal_num.c
UNIT_SRC  := $(wildcard tests/unit/test_*.c)

obj = $(patsubst %.c,$(B)/obj/%.o,$(1))
CORE_LIB  := $(B)/lib/libhccore.a
GEN_LIB   := $(B)/lib/libhcgen.a
SIM_LIB   := $(B)/lib/libhcsim.a
FIRMWARE  := $(B)/bin/firmware
SIMBIN    := $(B)/bin/sim
CLIS      := $(patsubst tools/cli/%.c,$(B)/bin/%,$(CLI_SRC))
TICKBENCH := $(B)/bin/tickbench
BUSPING   := $(B)/bin/busping
UNITS     := $(patsubst tests/unit/%.c,$(B)/test/%,$(UNIT_SRC))
JAR       := build/hc_types.jar

.SECONDARY:
# a recipe that fails or is interrupted leaves no half-written target behind (an empty ELF
# from an interrupted LTO link was taken as up to date)
.DELETE_ON_ERROR:
.PHONY: pil all deps sim test test-repeat unit integration integration-san spy view bench firmware-size lint clean gen fuzz fuzz-build soak m3-image
all: deps $(FIRMWARE) $(SIMBIN) $(CLIS) $(TICKBENCH) $(BUSPING) $(JAR) gen-py

deps:
	@tools/deps

# --- generated LCM code (never in the source tree) -------------------------
build/gen/c/hc_%.c build/gen/c/hc_%.h: lcmtypes/%.lcm | deps
	@mkdir -p build/gen/c
	$(call say,LCMGEN,$<)
	$(Q)$(LCM_GEN) --c --c-cpath build/gen/c --c-hpath build/gen/c --cinclude "" $<
gen-py: build/gen/python/hc/__init__.py
build/gen/python/hc/__init__.py: $(LCM_SRC) | deps
	@rm -rf build/gen/python && mkdir -p build/gen/python
	$(call say,LCMGEN,build/gen/python (lcmtypes/*.lcm))
	$(Q)$(LCM_GEN) --python --ppath build/gen/python $(LCM_SRC)
$(JAR): $(LCM_SRC) | deps
	@rm -rf build/gen/java && mkdir -p build/gen/java/classes
	$(call say,LCMGEN,build/gen/java (lcmtypes/*.lcm))
	$(Q)$(LCM_GEN) --java --jpath build/gen/java $(LCM_SRC)
	$(call say,JAVAC,build/gen/java/classes)
	$(Q)javac -nowarn -d build/gen/java/classes -cp $(LCM)/share/java/lcm.jar $$(find build/gen/java -name '*.java')
	$(call say,JAR,$@)
	$(Q)jar cf $@ -C build/gen/java/classes .

# Generated C is compiled without the project's strict warnings (not our code).
$(B)/obj/build/gen/c/%.o: build/gen/c/%.c
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(CC) $(CSTD) $(OPT) $(SANFLAGS) -w -I$(LCM)/include -Ibuild/gen/c -c $< -o $@

$(B)/obj/%.o: %.c | $(GEN_C)
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(CC) $(CFLAGS) $(if $(filter sim/% tests/%,$<),$(ODE_CFLAGS)) -c $< -o $@

# The row kernels of the harmonic relaxation (plain C, 32-bit lanes) are built with
# -O3 so that the host compiler vectorises them (docs/performance_harmonic.md).
$(B)/obj/firmware/harmonic/harmonic_kernel.o: CFLAGS += -O3

$(CORE_LIB): $(call obj,$(CORE_SRC))
	$(call say,AR,$@)
	@mkdir -p $(dir $@); rm -f $@; ar rcs $@ $^
$(GEN_LIB): $(call obj,$(GEN_C))
	$(call say,AR,$@)
	@mkdir -p $(dir $@); rm -f $@; ar rcs $@ $^
$(SIM_LIB): $(call obj,$(SIM_SRC)) $(GEN_LIB)
	$(call say,AR,$@)
	@mkdir -p $(dir $@); rm -f $@; ar rcs $@ $(call obj,$(SIM_SRC))

$(FIRMWARE): $(call obj,$(HAL_SRC)) $(CORE_LIB) $(GEN_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $^ $(LCM_LIBS) $(SODIUM_LIBS) -lm -o $@
$(SIMBIN): $(call obj,sim/sim_main.c) $(SIM_LIB) $(GEN_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $^ $(ODE_LIBS) $(LCM_LIBS) $(SODIUM_LIBS) -lm -lstdc++ -o $@
$(B)/bin/%: $(B)/obj/tools/cli/%.o $(call obj,$(CLI_LIB_SRC)) $(call obj,$(CLI_HAL_SRC)) $(CORE_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $(filter %.o,$^) $(filter %.a,$^) -lm -o $@
# a CLI's own parts beyond its main file: tools/cli/NAME_cmd/*.c (harmonic's bench and cspace,
# hbound's command line)
$(B)/bin/harmonic: $(call obj,$(wildcard tools/cli/harmonic_cmd/*.c))
$(B)/bin/hbound: $(call obj,$(wildcard tools/cli/hbound_cmd/*.c))

# build/bin/tickbench: the firmware's hal_main.c around loop_step on a recorded ARM_STATE
# sequence, for callgrind (make bench; tools/tickbench/tickbench.c).
$(TICKBENCH): $(B)/obj/tools/tickbench/tickbench.o $(call obj,$(filter-out firmware/hal/hal_main.c,$(HAL_SRC))) $(CORE_LIB) $(GEN_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $^ $(LCM_LIBS) $(SODIUM_LIBS) -lm -o $@

# build/bin/busping: loopback round trips, ARM_STATE -> firmware -> ARM_COMMAND and plain UDP
$(BUSPING): $(B)/obj/tools/busping/busping.o $(GEN_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $^ $(LCM_LIBS) -o $@

# Unit tests: one cmocka binary per tests/unit/test_*.c, linked with the core
# (and the sim library for tests of sim modules).
$(B)/test/%: $(B)/obj/tests/unit/%.o $(CORE_LIB) $(SIM_LIB) $(GEN_LIB)
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(CC) $(LDFLAGS) $^ -lcmocka $(ODE_LIBS) $(LCM_LIBS) $(SODIUM_LIBS) -lm -lstdc++ -o $@
# tests of HAL modules link the module itself (the HAL is not in the core library)
$(B)/test/test_hal_args: $(call obj,firmware/hal/hal_args.c firmware/hal/hal_num.c)

# --- fuzzing: libFuzzer harnesses under ASan + UBSan, Debian clang (tests/fuzz/README.md) ---
# `make fuzz` builds them and runs a short bounded pass over each (FUZZ_TIME seconds, default
# 4); `make fuzz FUZZ_RUNS=1000000` runs that many executions per harness instead.
FUZZ_CC    ?= clang
FUZZ_TIME  ?= 4
FUZZ_RUNS  ?=
FB         := build/fuzz
FUZZ_SAN   := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS := $(CSTD) $(WARN) -O1 -g $(FUZZ_SAN) -fsanitize=fuzzer-no-link -MMD -MP \
               -Ifirmware -Ibuild/gen/c -I$(LCM)/include -Itools/cli -Isim
fobj = $(patsubst %.c,$(FB)/obj/%.o,$(1))
FUZZ_BASE  := $(call fobj,$(CORE_SRC) $(GEN_C))
FUZZERS    := $(patsubst tests/fuzz/%.c,$(FB)/bin/%,$(wildcard tests/fuzz/fuzz_*.c))
define FUZZ_LINK
$(call say,LD,$@)
@mkdir -p $(dir $@)
$(Q)$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer $^ $(ODE_LIBS) $(LCM_LIBS) $(SODIUM_LIBS) -lm -lstdc++ -o $@
endef

$(FB)/obj/build/gen/c/%.o: build/gen/c/%.c
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(FUZZ_CC) $(CSTD) -O1 -g $(FUZZ_SAN) -fsanitize=fuzzer-no-link -w -I$(LCM)/include -Ibuild/gen/c -c $< -o $@
$(FB)/obj/%.o: %.c | $(GEN_C)
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) $(if $(filter sim/% tests/%,$<),$(ODE_CFLAGS)) -c $< -o $@

$(FB)/bin/fuzz_arm_state: $(call fobj,tests/fuzz/fuzz_arm_state.c firmware/hal/hal_lcm.c) $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_arm_command $(FB)/bin/fuzz_wrist_config: $(FB)/bin/%: $(FB)/obj/tests/fuzz/%.o $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_sim_control: $(call fobj,tests/fuzz/fuzz_sim_control.c sim/sim_wire.c) $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_operator_stop: $(call fobj,tests/fuzz/fuzz_operator_stop.c firmware/hal/hal_sign.c) $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_hal_args: $(call fobj,tests/fuzz/fuzz_hal_args.c firmware/hal/hal_args.c firmware/hal/hal_num.c) $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_sim_args: $(call fobj,tests/fuzz/fuzz_sim_args.c $(SIM_SRC)) $(FUZZ_BASE)
	$(FUZZ_LINK)
$(FB)/bin/fuzz_map: $(call fobj,tests/fuzz/fuzz_map.c tools/cli/lib/map_parse.c) $(FUZZ_BASE)
	$(FUZZ_LINK)

fuzz-build: deps $(FUZZERS) gen-py
	@$(PY) -c 'import atheris' 2>/dev/null || $(PY) -m pip install -q --disable-pip-version-check -r tools/requirements-fuzz.txt
fuzz: fuzz-build
	@tools/fuzz $(if $(FUZZ_RUNS),--runs $(FUZZ_RUNS),--time $(FUZZ_TIME))

# --- the user's commands ---------------------------------------------------
# Variables given on the make command line other than the Makefile's own (`make sim
# duration=2`, GNU make's MAKEOVERRIDES) go to tools/run as --make-var NAME=VALUE: a scenario
# key is applied like SET="key=value", anything else is refused (exit 2) with the SET= hint.
# NOPLOT=1: tools/run --no-plot (no PNGs; `tools/plot out/<run>` draws them later).
NOPLOT  ?=
MAKEFILE_VARS := CC CSTD WARN OPT SAN V NOPLOT SCENARIO SET CFLAGS LDFLAGS PY LCM LCM_GEN FUZZ_CC FUZZ_TIME FUZZ_RUNS SOAK_S SOAK_SCENARIO QUICK IT \
                 N LOAD LOG RUN PORT HTTP_PORT PIL_QUICK PIL_ONLY M3_MAIN
CMDLINE_VARS = $(filter-out $(MAKEFILE_VARS),$(foreach v,$(.VARIABLES),$(if $(filter command line,$(origin $(v))),$(v))))
shq = '$(subst ','\'',$(1))'
sim: all
	@tools/lo-route --quiet
	$(PY) tools/run --interactive-port $(if $(filter-out 0,$(NOPLOT)),--no-plot )$(SCENARIO) $(SET) $(foreach v,$(sort $(CMDLINE_VARS)),--make-var $(call shq,$(v)=$($(v))))

# Skipped tests are recorded in build/test-skips/ (one file per stage; tools/test-skips):
# `make test` lists them with their reasons at its end, .ci/run fails on one it does not allow.
SKIPS := build/test-skips
SKIP_SFX := $(if $(filter 1,$(SAN)),-san)
unit: deps $(UNITS)
	@mkdir -p $(B)/unit-logs; fail=0; for t in $(UNITS); do echo "== $$t"; \
	  $$t > $(B)/unit-logs/$${t##*/}.log 2>&1 || fail=1; cat $(B)/unit-logs/$${t##*/}.log; done; \
	  $(PY) tools/test-skips unit --skips $(SKIPS)/unit$(SKIP_SFX).txt \
	    $(foreach t,$(UNITS),$(B)/unit-logs/$(notdir $(t)).log); exit $$fail

integration: all
	$(PY) tests/integration/run.py --skips $(SKIPS)/integration.txt discover -s tests/integration -p 'test_*.py' -v

# The integration tests again with the ASan+UBSan builds of sim and firmware: every test, or
# the modules named in IT (IT="test_malformed test_signed"; .ci/run runs such a subset).
# HC_SANITIZED=1 tells real-time tests that the binaries are slower (tests/integration/itutil.py).
SAN_ENV = HC_SANITIZED=1 HC_SIM_BIN=build/san/bin/sim HC_FIRMWARE_BIN=build/san/bin/firmware \
  HC_HBOUND_BIN=build/san/bin/hbound HC_ACCDESIGN_BIN=build/san/bin/accdesign
integration-san: all
	@$(MAKE) --no-print-directory SAN=1 build/san/bin/sim build/san/bin/firmware build/san/bin/hbound build/san/bin/accdesign
ifeq ($(strip $(IT)),)
	$(SAN_ENV) $(PY) tests/integration/run.py --skips $(SKIPS)/integration-san.txt --suite integration-san discover -s tests/integration -p 'test_*.py'
else
	$(SAN_ENV) PYTHONPATH=tests/integration $(PY) tests/integration/run.py --skips $(SKIPS)/integration-san.txt --suite integration-san $(IT)
endif

test: deps
	@rm -f $(SKIPS)/unit.txt $(SKIPS)/integration.txt
	@$(MAKE) --no-print-directory unit && $(MAKE) --no-print-directory integration && \
	  $(MAKE) --no-print-directory firmware-size; rc=$$?; $(PY) tools/test-skips report; exit $$rc

# `make test` N times in a row with a heavy job beside it, each run's verdict and wall time
# (tools/test-repeat; docs/reliability.md §4): LOAD=cpu (or 1: a busy loop per core), sim
# (`make sim` over and over), none.
N    ?= 5
LOAD ?= cpu
test-repeat: deps
	tools/test-repeat -n $(N) --load $(LOAD)

spy: all
	tools/spy

# The run live in a browser (tools/view, docs/viewer.md): `make view` watches the interactive
# port 7667 where `make sim` runs; `make view LOG=out/<run>/run.lcmlog` replays a log;
# `make view RUN=out/<run>` or `PORT=N` a run on a private port; HTTP_PORT=N the web port.
view: all
	$(PY) tools/view $(if $(LOG),--log $(LOG)) $(if $(RUN),--run $(RUN)) $(if $(PORT),--port $(PORT)) $(if $(HTTP_PORT),--http-port $(HTTP_PORT))

# The performance figures (tools/bench, docs/performance.md): a table and out/bench/bench.json,
# each figure against a reference measured in the same run. QUICK=1: shorter runs (<= 1 min).
# Not part of `make test`. The bench-only Python packages (tools/requirements-bench.txt, when
# present) are installed into .venv once (stamp .venv/.bench-requirements).
QUICK ?=
BENCH_REQ := $(wildcard tools/requirements-bench.txt)
.venv/.bench-requirements: $(BENCH_REQ) | deps
	$(if $(BENCH_REQ),$(PY) -m pip install -q --disable-pip-version-check -r $(BENCH_REQ))
	@touch $@
bench: all $(TICKBENCH) $(BUSPING) .venv/.bench-requirements
	$(PY) tools/bench $(if $(QUICK),--quick)

# The real-time clock for SOAK_S seconds (default 10 minutes): sequence gaps, drops, deadline
# misses, tick jitter, the kernel's UDP errors; exit 1 on a gap or drop (docs/reliability.md).
SOAK_S ?= 600
SOAK_SCENARIO ?= unmodelled
soak: all
	$(PY) tools/soak --duration $(SOAK_S) --scenario $(SOAK_SCENARIO) $(SET)

firmware-size: deps
	@tools/firmware-size

# --- the Cortex-M3 board image for QEMU's netduino2 (docs/m3_target.md) ----------------------
# `make m3-image [M3_MAIN=file.c]` cross-compiles the core (CORE_SRC), the board library
# (firmware/board/*.c but the mains: board_echo.c and any *main*.c) and the one main M3_MAIN
# with tools/firmware-size's flags (LTO) into build/m3img/$(basename $(notdir M3_MAIN)).elf,
# and builds the instruction-count plugin build/m3img/tickcount.so (host gcc). build/m3img/,
# not build/m3/, which tools/firmware-size deletes and rewrites on every run.
M3_MAIN   ?= firmware/board/board_echo.c
M3B       := build/m3img
M3_CC     := arm-none-eabi-gcc
M3_CFLAGS := -mcpu=cortex-m3 -mthumb -Os -flto -ffunction-sections -fdata-sections -std=c11 \
             -Wall -Wextra -Werror -Ifirmware -MMD -MP
M3_STACK  ?= 8192
M3_LDFLAGS := -mcpu=cortex-m3 -mthumb -Os -flto -nostartfiles --specs=nano.specs --specs=nosys.specs \
              -Wl,--gc-sections -Wl,--defsym=_stack_size=$(M3_STACK) -Wl,-T,tools/embedded/m3.ld
BOARD_MAINS := firmware/board/board_echo.c $(wildcard firmware/board/*main*.c)
BOARD_LIB_SRC := $(filter-out $(BOARD_MAINS) $(M3_MAIN),$(wildcard firmware/board/*.c))
M3_ELF    := $(M3B)/$(basename $(notdir $(M3_MAIN))).elf
M3_OBJS   := $(patsubst %.c,$(M3B)/obj/%.o,$(CORE_SRC) $(BOARD_LIB_SRC) $(M3_MAIN))
TICKCOUNT := $(M3B)/tickcount.so

m3-image: $(M3_ELF) $(TICKCOUNT)
# The PIL image (firmware/board/pil_main.c: loop_step on the board, the link to
# build/bin/firmware --target m3) is part of `make all`.
PIL_ELF   := $(M3B)/pil_main.elf
PIL_OBJS  := $(patsubst %.c,$(M3B)/obj/%.o,$(CORE_SRC) $(filter-out $(BOARD_MAINS),$(wildcard firmware/board/*.c)) firmware/board/pil_main.c)
$(PIL_ELF): $(PIL_OBJS) tools/embedded/m3.ld
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(M3_CC) $(M3_LDFLAGS) -Wl,-Map,$(@:.elf=.map) $(PIL_OBJS) -o $@
	$(Q)arm-none-eabi-size $@
# (here, not on the line above: a prerequisite list expands its variables where it is read)
all: $(PIL_ELF) $(TICKCOUNT)
$(M3B)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(M3_CC) $(M3_CFLAGS) -c $< -o $@
$(M3_ELF): $(M3_OBJS) tools/embedded/m3.ld
	@mkdir -p $(dir $@)
	$(call say,LD,$@)
	$(Q)$(M3_CC) $(M3_LDFLAGS) -Wl,-Map,$(@:.elf=.map) $(M3_OBJS) -o $@
	$(Q)arm-none-eabi-size $@
$(TICKCOUNT): tools/embedded/qemu-plugin/tickcount.c tools/embedded/qemu-plugin/qemu-plugin.h
	@mkdir -p $(dir $@)
	$(call say,CC,$@)
	$(Q)$(CC) -std=c11 -D_POSIX_C_SOURCE=200809L $(WARN) -O2 -fPIC -shared \
	    -Itools/embedded/qemu-plugin $< -o $@

# Processor in the loop: a representative set of scenarios on the M3 board in QEMU, lockstep,
# instructions per tick and the bit-identity with the host firmware (tools/pil, docs/m3_target.md).
pil: all
	@$(PY) tools/pil $(if $(PIL_QUICK),--quick) $(if $(PIL_ONLY),--only $(PIL_ONLY))

# cppcheck + clang-tidy over firmware/, sim/, tools/cli/ (suppressions: tools/lint-suppressions.txt)
lint: deps $(GEN_C)
	@tools/lint

clean:
	rm -rf build

-include $(shell find build -name '*.d' 2>/dev/null)
