/* fw_port.h - the PIL firmware's frame I/O: everything the application
 * (pil_main.c) knows of the bus. This build implements it over the UART as
 * an slcan (Lawicel ASCII) link (fw_port_slcan.c); a board with a CAN
 * controller implements the same three functions with its driver (bxCAN,
 * FDCAN, MCAN: a TX mailbox write and an RX FIFO read) and nothing else
 * changes. No heap, no stdio, never blocks for long. */
#ifndef FW_PORT_H
#define FW_PORT_H

#include <stdint.h>
#include "pyfc/fc_can.h"

/* fw_port_poll's results */
#define FW_PORT_NONE 0   /* nothing received yet */
#define FW_PORT_FRAME 1  /* *f holds one received frame */
#define FW_PORT_CLOSED 2 /* the host closed the channel (slcan "C"); a CAN driver: bus-off */

typedef struct {
    uint32_t rx_bytes, tx_bytes;   /* on the link (UART bytes; a CAN driver may count frames' bytes) */
    uint32_t rx_frames, tx_frames; /* frames delivered / sent */
    uint32_t errors;               /* malformed input, refused frames */
} fw_port_stats;

void fw_port_init(void);
/* Never blocks: one received frame per call at most. */
int fw_port_poll(fc_can_frame *f);
/* Queues one frame for the bus; 0 on success, -1 when the channel is closed or
 * the frame is not a standard-ID frame of a valid length (blocks only while
 * the transmitter is full). */
int fw_port_send(const fc_can_frame *f);
const fw_port_stats *fw_port_get_stats(void);

#endif /* FW_PORT_H */
