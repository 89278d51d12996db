/* fw_startup.c - the start-up and the semihosting of the example's firmware builds
 * (fw_startup.h), for the mps2-an386 Cortex-M4F and link.ld. */
#include <stdint.h>

#include "fw_startup.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
#define CPACR (*(volatile uint32_t *)0xE000ED88u)

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void fw_put(const char *s) { (void)semihost(0x04, s); }

void fw_exit(int status)
{
    /* SYS_EXIT: ADP_Stopped_ApplicationExit -> qemu exits 0, RunTimeErrorUnknown -> 1 */
    (void)semihost(0x18, (const void *)(uintptr_t)(status == 0 ? 0x20026u : 0x20023u));
    for (;;) {
    }
}

void Reset_Handler(void);
void Fault_Handler(void);

void __attribute__((noreturn)) Reset_Handler(void)
{
    CPACR |= 0xFu << 20; /* CP10/CP11 full access: enable the FPU */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;)
        *d++ = *s++;
    for (uint32_t *d = &_sbss; d < &_ebss;)
        *d++ = 0;
    fw_exit(fw_main());
}

void Fault_Handler(void)
{
    fw_put("FAULT\n");
    fw_exit(1);
}

typedef void (*fw_vector)(void);
__attribute__((section(".vectors"), used)) static const fw_vector vectors[16] = {
    (fw_vector)(uintptr_t)&_estack, Reset_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, Fault_Handler, 0, 0, 0, 0, Fault_Handler, Fault_Handler, 0,
    Fault_Handler, Fault_Handler,
};
