/* fw_startup.h - what every firmware build of the example shares (fw_startup.c): the
 * vector table, the reset handler (FPU on, .data copied, .bss zeroed, then fw_main), the
 * fault handler, and semihosting output and exit (QEMU's, or a debugger's). A program
 * defines fw_main(); its return value is the exit status (0: qemu exits 0). */
#ifndef FW_STARTUP_H
#define FW_STARTUP_H

int fw_main(void);
void fw_put(const char *s); /* SYS_WRITE0 */
void fw_exit(int status) __attribute__((noreturn));

#endif
