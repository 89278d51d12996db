/* fw_uart.c - CMSDK APB UART, polled (registers: ARM DDI 0479, "APB UART"). */
#include "fw_uart.h"

#define UART_DATA 0x000u
#define UART_STATE 0x004u /* bit 0 TX buffer full, bit 1 RX buffer full, 2/3 overruns (write 1 to clear) */
#define UART_CTRL 0x008u  /* bit 0 TX enable, bit 1 RX enable */
#define UART_BAUDDIV 0x010u
#define STATE_TXFULL 0x1u
#define STATE_RXFULL 0x2u
#define STATE_OVERRUNS 0xCu

static volatile uint32_t *uart;

static volatile uint32_t *reg(uint32_t off) { return uart + off / 4u; }

void fw_uart_init(uint32_t base, uint32_t bauddiv)
{
    uart = (volatile uint32_t *)(uintptr_t)base;
    *reg(UART_CTRL) = 0u;
    *reg(UART_BAUDDIV) = bauddiv < 16u ? 16u : bauddiv; /* the UART needs a divider >= 16 */
    *reg(UART_STATE) = STATE_OVERRUNS;
    *reg(UART_CTRL) = 0x3u;
}

int fw_uart_getc(uint8_t *b)
{
    if (!(*reg(UART_STATE) & STATE_RXFULL))
        return 0;
    *b = (uint8_t)(*reg(UART_DATA) & 0xFFu);
    return 1;
}

void fw_uart_putc(uint8_t b)
{
    while (*reg(UART_STATE) & STATE_TXFULL) {
    }
    *reg(UART_DATA) = b;
}
