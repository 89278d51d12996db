/* fw_port_slcan.c - fw_port.h over UART0 as an slcan link (fw_slcan.h). */
#include "fw_port.h"
#include "fw_slcan.h"
#include "fw_uart.h"

#ifndef FW_UART_BASE
#define FW_UART_BASE 0x40004000u /* mps2-an386 UART0 */
#endif
#ifndef FW_UART_BAUDDIV
#define FW_UART_BAUDDIV 217u /* 25 MHz / 115200; QEMU does not pace the line */
#endif

static fw_slcan slcan;
static fw_port_stats stats;
static uint32_t send_errors;

static void put_bytes(const char *p, int n)
{
    for (int i = 0; i < n; i++)
        fw_uart_putc((uint8_t)p[i]);
    stats.tx_bytes += (uint32_t)n;
}

void fw_port_init(void)
{
    fw_uart_init(FW_UART_BASE, FW_UART_BAUDDIV);
    fw_slcan_init(&slcan);
}

int fw_port_poll(fc_can_frame *f)
{
    uint8_t b;
    /* bounded: one line's worth per call, so the caller keeps control */
    for (int i = 0; i < FW_SLCAN_LINE + 2 && fw_uart_getc(&b); i++) {
        char reply[FW_SLCAN_REPLY];
        int n;
        stats.rx_bytes++;
        const int r = fw_slcan_feed(&slcan, b, f, reply, &n);
        put_bytes(reply, n);
        if (r == FW_SLCAN_FRAME) {
            stats.rx_frames++;
            return FW_PORT_FRAME;
        }
        if (r == FW_SLCAN_CLOSED)
            return FW_PORT_CLOSED;
    }
    return FW_PORT_NONE;
}

int fw_port_send(const fc_can_frame *f)
{
    char line[FW_SLCAN_LINE];
    const int n = slcan.open ? fw_slcan_format(f, line) : -1;
    if (n < 0) {
        send_errors++;
        return -1;
    }
    put_bytes(line, n);
    stats.tx_frames++;
    return 0;
}

const fw_port_stats *fw_port_get_stats(void)
{
    stats.errors = slcan.errors + send_errors;
    return &stats;
}
