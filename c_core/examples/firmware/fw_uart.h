/* fw_uart.h - polled driver of the ARM CMSDK APB UART (mps2-an386 UART0 at
 * 0x40004000; QEMU's cmsdk-apb-uart). No interrupts: the application polls. */
#ifndef FW_UART_H
#define FW_UART_H

#include <stdint.h>

void fw_uart_init(uint32_t base, uint32_t bauddiv);
/* 1 and *b set when a byte was waiting, else 0 */
int fw_uart_getc(uint8_t *b);
/* waits while the transmit holding register is full */
void fw_uart_putc(uint8_t b);

#endif /* FW_UART_H */
