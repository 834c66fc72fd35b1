# Bare-metal Cortex-M4F firmware running pdcodegen's generated PD+ controller for a spec's robot
# (default: the paper's two-link arm), emulated by QEMU's mps2-an386 machine. Targets:
#   build (default), run    the spec's closed loop (firmware.elf); run under QEMU with a time limit
#   probe, probe-run        stack and instructions per generated function (probe.elf), for
#                           the spec's robot
#   size                    size_report.py: flash, RAM, stack per function, float and double
#   analyse                 cppcheck (+ MISRA addon) and gcc -fanalyzer (STATIC_ANALYSIS.md)
#   clean
#   make run SPEC=<spec>    any spec with a trajectory, simulation settings and linear gains,
#                           e.g. SPEC=../../derive/puma560.yaml, or one `pdcodegen init` wrote
#   make GEN_DIR=<folder>   use code generated elsewhere with --precision float
#                           (it must hold <robot>/<robot>.h and <robot>/<robot>.c)
#   make PYTHON=<python>    the Python with pdcodegen's dependencies (default: the repository's
#                           .venv/bin/python); this checkout's src/ comes first on its path

ROOT     := $(abspath ../..)
SPEC     ?= $(ROOT)/derive/twolink.yaml
TIMEOUT  ?= 120
OPT      ?= -O2   # objects do not depend on it: use one BUILD folder per OPT
VENV_PYTHON := $(wildcard $(ROOT)/.venv/bin/python)
# expanded only where used: `make clean` needs no Python
PYTHON   ?= $(or $(VENV_PYTHON),$(error no $(ROOT)/.venv/bin/python (see the README's quick \
            start), and no PYTHON=<python with pdcodegen's dependencies> given))
PDCODEGEN_PYTHON = PYTHONPATH=$(ROOT)/src$(if $(PYTHONPATH),:$(PYTHONPATH)) $(PYTHON)

# The robot is the spec's: its name picks the generated files (and the default build folder,
# so builds of different robots never mix).
ifneq ($(filter-out clean,$(or $(MAKECMDGOALS),build)),)
ROBOT    := $(shell $(PDCODEGEN_PYTHON) scenario.py $(SPEC) --name)
ifeq ($(ROBOT),)
$(error cannot read the robot of SPEC=$(SPEC) (the line above says why))
endif
endif
BUILD    ?= build/$(ROBOT)
GEN_DIR  ?= $(BUILD)/gen

CC       := arm-none-eabi-gcc
SIZE     := arm-none-eabi-size
QEMU     := qemu-system-arm

ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
CFLAGS   := $(ARCH) -std=c99 $(OPT) -g -ffunction-sections -fdata-sections \
            -Wall -Wextra -Werror -pedantic -Wdouble-promotion
LDFLAGS  := $(ARCH) -T mps2_an386.ld -nostartfiles --specs=nano.specs -Wl,--gc-sections
LDLIBS   := -lm
# -icount shift=0: one instruction per virtual nanosecond, so SysTick counts instructions and
# a run is deterministic.
QEMUFLAGS := -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
             -semihosting-config enable=on,target=native -icount shift=0

GEN      := $(GEN_DIR)/$(ROBOT)
SCENARIO := $(BUILD)/scenario/scenario.h
SUPPORT  := startup.c semihosting.c measure.c text.c
SOURCES  := $(SUPPORT) main.c $(GEN)/$(ROBOT).c
OBJECTS  := $(patsubst %.c,$(BUILD)/obj/%.o,$(notdir $(SOURCES)))
ELF      := $(BUILD)/firmware.elf
PROBE_OBJECTS := $(patsubst %.c,$(BUILD)/obj/%.o,$(SUPPORT) probe.c $(ROBOT).c)
PROBE_ELF := $(BUILD)/probe.elf

vpath %.c . $(GEN)

.PHONY: build run probe probe-run size analyse clean FORCE
build: $(ELF)

# From the spec, every time (scenario.py leaves it untouched when nothing changed): a SPEC=
# given on the command line may be older than the header of another spec.
$(SCENARIO): FORCE
	$(PDCODEGEN_PYTHON) scenario.py $(SPEC) --header $@

# Generated on demand only when GEN_DIR is the default folder under build/; again when the
# spec or the generator changes.
GENERATOR := $(wildcard ../../src/pdcodegen/*.py ../../src/pdcodegen/*/*.py ../../templates/c/*)
$(BUILD)/gen/$(ROBOT)/$(ROBOT).c $(BUILD)/gen/$(ROBOT)/$(ROBOT).h &: $(SPEC) $(GENERATOR)
	$(PDCODEGEN_PYTHON) -m pdcodegen derive $(SPEC) --precision float -o $(BUILD)/gen

$(BUILD)/obj/%.o: %.c $(GEN)/$(ROBOT).h $(SCENARIO) $(wildcard *.h) | $(BUILD)/obj
	$(CC) $(CFLAGS) -I$(GEN) -I$(dir $(SCENARIO)) -c $< -o $@

$(BUILD)/obj:
	mkdir -p $@

$(ELF): $(OBJECTS) mps2_an386.ld
	$(CC) $(LDFLAGS) -Wl,-Map=$(BUILD)/firmware.map $(OBJECTS) $(LDLIBS) -o $@
	$(SIZE) $@

probe: $(PROBE_ELF)

$(PROBE_ELF): $(PROBE_OBJECTS) mps2_an386.ld
	$(CC) $(LDFLAGS) -Wl,-Map=$(BUILD)/probe.map $(PROBE_OBJECTS) $(LDLIBS) -o $@

# QEMU writes semihosting output to its stderr; 2>&1 puts it on make's stdout.
run: $(ELF)
	timeout $(TIMEOUT) $(QEMU) $(QEMUFLAGS) -kernel $(ELF) 2>&1

probe-run: $(PROBE_ELF)
	timeout $(TIMEOUT) $(QEMU) $(QEMUFLAGS) -kernel $(PROBE_ELF) 2>&1

size:
	$(PDCODEGEN_PYTHON) size_report.py --spec $(SPEC) --build $(BUILD)/size \
	    --write $(if $(filter twolink,$(ROBOT)),size.md,size-$(ROBOT).md)

CPPCHECK_FLAGS := --enable=all --inconclusive --std=c99 --addon=misra -q \
                  --suppress=missingIncludeSystem --template='{file}:{line}: {severity}: {id}'
ANALYZER_FLAGS := -fanalyzer -Wall -Wextra -pedantic -Wconversion -Wdouble-promotion -Wshadow \
                  -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Wfloat-equal -Werror

# The generated code alone is a library: its public functions are unused within it. Then the
# firmware's own files, against it.
analyse: $(GEN)/$(ROBOT).c $(SCENARIO) | $(BUILD)/obj
	cppcheck $(CPPCHECK_FLAGS) --suppress=unusedFunction -I$(GEN) $(GEN)/$(ROBOT).c
	$(CC) $(ARCH) -std=c99 $(OPT) $(ANALYZER_FLAGS) -c $(GEN)/$(ROBOT).c -o $(BUILD)/obj/analysed.o
	cppcheck $(CPPCHECK_FLAGS) -I$(GEN) -I$(dir $(SCENARIO)) -I. $(SUPPORT) main.c
	cppcheck $(CPPCHECK_FLAGS) -I$(GEN) -I$(dir $(SCENARIO)) -I. $(SUPPORT) probe.c

clean:
	rm -rf $(BUILD)  # without BUILD=: build/, every robot's
