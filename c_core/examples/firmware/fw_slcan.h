/* fw_slcan.h - the slcan (Lawicel CAN232/CANUSB ASCII) protocol, device side,
 * as python-can's interface="slcan" and Linux's slcand speak it. Pure code:
 * bytes in, frames and reply bytes out (fw_port_slcan.c wires it to the UART;
 * slcan_host.c to stdin/stdout for the host test).
 *
 * Host -> device, each line ended by CR:
 *   tIIILDD..      classic frame, 11-bit ID, L = 0..8 data bytes   reply "z\r"
 *   dIIILDD..      CAN FD frame, L = the FD DLC code 0..F           reply "z\r"
 *   bIIILDD..      CAN FD frame with bit-rate switch                reply "z\r"
 *   O, L           open (L: listen only: frames from the host refused), C close
 *   Sn, Yn, sXXYY  bit rates (accepted, no bus to set)               reply "\r"
 *   V, v, N, F     versions, serial number, status flags            "V1013\r", "v1013\r", "NPYFC\r", "F00\r"
 *   X, Z, M, m     auto-poll, timestamps, acceptance code/mask      reply "\r" (ignored)
 *   anything else, a bad line, a frame while closed                 reply BEL (0x07)
 * Extended (T, D, B) and remote (r, R) frames are refused: the protocol is 11-bit.
 * Device -> host: received frames in the same t/d/b format (b when f->fd). */
#ifndef FW_SLCAN_H
#define FW_SLCAN_H

#include <stdint.h>
#include "pyfc/fc_can.h"

/* longest line: 'b' + 3 ID + 1 DLC + 128 hex + CR */
#define FW_SLCAN_LINE 140
/* longest reply */
#define FW_SLCAN_REPLY 8

/* fw_slcan_feed's results */
#define FW_SLCAN_NONE 0
#define FW_SLCAN_FRAME 1
#define FW_SLCAN_CLOSED 2

typedef struct {
    char line[FW_SLCAN_LINE];
    int len;      /* bytes in line */
    int overflow; /* the line outgrew the buffer: refused at its CR */
    int open;     /* 0 closed, 1 open, 2 listen only */
    uint32_t errors;
} fw_slcan;

void fw_slcan_init(fw_slcan *s);
/* One received byte. At a CR the line is executed: FW_SLCAN_FRAME with *f
 * filled, FW_SLCAN_CLOSED on C, else FW_SLCAN_NONE; reply[0..*reply_len) is
 * what to send back (may be empty). */
int fw_slcan_feed(fw_slcan *s, uint8_t b, fc_can_frame *f, char reply[FW_SLCAN_REPLY], int *reply_len);
/* The line of a frame (CR included) into out[FW_SLCAN_LINE]; its length, or -1
 * for a frame it cannot carry (ID > 0x7FF, bad length, or over FC_CAN_MAX_DATA). */
int fw_slcan_format(const fc_can_frame *f, char out[FW_SLCAN_LINE]);

#endif /* FW_SLCAN_H */
