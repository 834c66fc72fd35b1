/*
 * Instruction counts and peak stack of calls on a Cortex-M4 (see measure.h).
 * Part of pdcodegen's firmware example (not generated).
 */
#include "measure.h"

/* SysTick, counting down at the core clock; under QEMU -icount the clock is instruction-driven. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu
#define SYST_ENABLE_CORE_CLOCK 0x5u

#define STACK_PAINT 0xC5AC5AC5u

/*
 * Under -icount shift=0 one tick of the mps2's 25 MHz SysTick is 40 instructions, so one
 * measurement is coarse and, in a loop of fixed length, biased by the phase it keeps starting at.
 * Spinning 3k instructions first, k cycling through 1..40 (3 and 40 coprime), starts the
 * measurements at every phase of the tick equally often: summed ticks times 40 count
 * instructions.
 */
#define DITHER_PERIOD 40u

void measure_init(void)
{
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = SYST_ENABLE_CORE_CLOCK;
}

/* noinline: measure_nothing must pay the same call overhead as a measurement elsewhere */
__attribute__((noinline)) uint32_t measure_start(void)
{
    static uint32_t dither_phase;
    uint32_t spins = dither_phase + 1u;
    dither_phase = (dither_phase + 1u) % DITHER_PERIOD;
    __asm__ volatile("1: subs %0, %0, #1\n\tnop\n\tbne 1b" : "+r"(spins) : : "cc");
    return SYST_CVR;
}

__attribute__((noinline)) uint32_t measure_ticks_since(uint32_t start)
{
    return (start - SYST_CVR) & SYST_MASK;
}

uint32_t measure_calibrate(void)
{
    uint32_t loops = MEASURE_CALIBRATION_INSTRUCTIONS / 2u;
    const uint32_t start = SYST_CVR;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(loops) : : "cc");
    return measure_ticks_since(start);
}

uint64_t measure_nothing(uint32_t count)
{
    uint64_t ticks = 0u;
    uint32_t k;
    for (k = 0u; k < count; ++k) {
        const uint32_t start = measure_start();
        __asm__ volatile("" ::: "memory");
        ticks += measure_ticks_since(start);
    }
    return ticks;
}

/* Writing below the stack pointer is safe here: no interrupt is enabled to push a frame there. */
uint32_t measure_stack(void (*call)(void), uint32_t limit)
{
    uintptr_t sp;
    volatile uint32_t *below;
    uint32_t words = limit / 4u;
    uint32_t untouched;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    below = (volatile uint32_t *)(sp - words * 4u);
    for (untouched = 0u; untouched < words; ++untouched) {
        below[untouched] = STACK_PAINT;
    }
    call();
    for (untouched = 0u; untouched < words; ++untouched) {
        if (below[untouched] != STACK_PAINT) {
            break;
        }
    }
    return (words - untouched) * 4u;
}
