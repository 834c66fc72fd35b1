/*
 * What a call costs on the target: instructions (SysTick under QEMU -icount shift=0) and peak
 * stack (painting the stack below the caller and looking for the lowest word touched).
 * Part of pdcodegen's firmware example (not generated).
 */
#ifndef MEASURE_H
#define MEASURE_H

#include <stdint.h>

#define MEASURE_CALIBRATION_INSTRUCTIONS 200000u

/* Starts SysTick free-running at the core clock, without interrupts. */
void measure_init(void);

/* A SysTick reading to pass to measure_ticks_since, taken at a varying phase of the tick. */
uint32_t measure_start(void);
uint32_t measure_ticks_since(uint32_t start);

/* Ticks taken by MEASURE_CALIBRATION_INSTRUCTIONS known instructions. */
uint32_t measure_calibrate(void);

/* Ticks summed over `count` measurements around nothing: the overhead of measuring. */
uint64_t measure_nothing(uint32_t count);

/* Bytes of stack below the caller's stack pointer that call() touched, up to `limit`. */
uint32_t measure_stack(void (*call)(void), uint32_t limit);

#endif /* MEASURE_H */
