/*
 * Reset and fault handling for a Cortex-M4F: vector table, FPU on, .data copied from flash,
 * .bss zeroed, then main(). Part of pdcodegen's firmware example (not generated).
 */
#include <stdint.h>

#include "semihosting.h"

/* From mps2_an386.ld. Arrays, so that the copy loops index one object instead of comparing
 * pointers to different ones. */
extern uint32_t __stack_top[];
extern uint32_t __data_start[];
extern uint32_t __data_end[];
extern const uint32_t __data_load[];
extern uint32_t __bss_start[];
extern uint32_t __bss_end[];
extern int main(void);

void Reset_Handler(void) __attribute__((noreturn));
void Fault_Handler(void) __attribute__((noreturn));
void Default_Handler(void) __attribute__((noreturn));
/* a control-loop firmware defines its own SysTick_Handler (see README, "Firmware") */
void SysTick_Handler(void) __attribute__((weak, noreturn, alias("Default_Handler")));

#define CPACR (*(volatile uint32_t *)0xE000ED88u)
#define CPACR_CP10_CP11_FULL (0xFu << 20)

/* Initial stack pointer, then the handlers of exceptions 1-15 (the board's IRQs are not used). */
__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)__stack_top,
    (uintptr_t)Reset_Handler,
    (uintptr_t)Default_Handler, /* NMI */
    (uintptr_t)Fault_Handler,   /* HardFault */
    (uintptr_t)Fault_Handler,   /* MemManage */
    (uintptr_t)Fault_Handler,   /* BusFault */
    (uintptr_t)Fault_Handler,   /* UsageFault, also an FPU instruction with the FPU off */
    0, 0, 0, 0,
    (uintptr_t)Default_Handler, /* SVCall */
    (uintptr_t)Default_Handler, /* DebugMonitor */
    0,
    (uintptr_t)Default_Handler, /* PendSV */
    (uintptr_t)SysTick_Handler,
};

void Reset_Handler(void)
{
    /* The FPU is off after reset; the first floating-point instruction would fault, and with
     * -mfloat-abi=hard the compiler may use FPU registers anywhere after this point. */
    CPACR |= CPACR_CP10_CP11_FULL;
    __asm__ volatile("dsb\n\tisb" ::: "memory");

    const uint32_t data_words = ((uintptr_t)__data_end - (uintptr_t)__data_start) / 4u;
    const uint32_t bss_words = ((uintptr_t)__bss_end - (uintptr_t)__bss_start) / 4u;
    uint32_t i;
    for (i = 0u; i < data_words; ++i) {
        __data_start[i] = __data_load[i];
    }
    for (i = 0u; i < bss_words; ++i) {
        __bss_start[i] = 0u;
    }
    semihosting_exit(main() == 0);
}

void Fault_Handler(void)
{
    semihosting_write("firmware: fault\n");
    semihosting_exit(0);
}

void Default_Handler(void)
{
    semihosting_write("firmware: unexpected exception\n");
    semihosting_exit(0);
}
