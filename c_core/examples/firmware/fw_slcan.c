/* fw_slcan.c - slcan device side (fw_slcan.h). */
#include "fw_slcan.h"

#define CR '\r'
#define BEL '\a'

/* the CAN FD DLC codes 9..15 */
static const uint8_t fd_len[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};

void fw_slcan_init(fw_slcan *s)
{
    s->len = 0;
    s->overflow = 0;
    s->open = 0;
    s->errors = 0;
}

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    return -1;
}

/* n hex digits at p, or -1 */
static long hex_field(const char *p, int n)
{
    long v = 0;
    for (int i = 0; i < n; i++) {
        const int d = hex_digit(p[i]);
        if (d < 0)
            return -1;
        v = v * 16 + d;
    }
    return v;
}

/* t/d/b lines: 1 when *f was filled */
static int parse_frame(const char *l, int len, fc_can_frame *f)
{
    if (len < 5)
        return 0;
    const long id = hex_field(l + 1, 3);
    const int code = hex_digit(l[4]);
    if (id < 0 || id > 0x7FF || code < 0)
        return 0;
    const int fd = l[0] != 't';
    if (!fd && code > 8)
        return 0;
    const int n = fd_len[code];
    if (n > FC_CAN_MAX_DATA || len != 5 + 2 * n)
        return 0;
    for (int i = 0; i < n; i++) {
        const long v = hex_field(l + 5 + 2 * i, 2);
        if (v < 0)
            return 0;
        f->data[i] = (uint8_t)v;
    }
    for (int i = n; i < FC_CAN_MAX_DATA; i++)
        f->data[i] = 0;
    f->id = (uint32_t)id;
    f->dlc = (uint8_t)n;
    f->fd = (uint8_t)fd;
    return 1;
}

static int reply_str(char *reply, const char *s)
{
    int n = 0;
    while (s[n] && n < FW_SLCAN_REPLY) {
        reply[n] = s[n];
        n++;
    }
    return n;
}

static int execute(fw_slcan *s, fc_can_frame *f, char *reply, int *reply_len)
{
    const char *l = s->line;
    const int len = s->len;
    *reply_len = 0;
    if (len == 0) /* an empty line (python-can's "no data bit rate"): nothing to do */
        return FW_SLCAN_NONE;
    switch (l[0]) {
    case 't':
    case 'd':
    case 'b':
        if (s->open == 1 && parse_frame(l, len, f)) {
            *reply_len = reply_str(reply, "z\r");
            return FW_SLCAN_FRAME;
        }
        break;
    case 'O':
    case 'L':
        if (len == 1) {
            s->open = l[0] == 'O' ? 1 : 2;
            *reply_len = reply_str(reply, "\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'C':
        if (len == 1) {
            s->open = 0;
            *reply_len = reply_str(reply, "\r");
            return FW_SLCAN_CLOSED;
        }
        break;
    case 'S':
        if (len == 2 && l[1] >= '0' && l[1] <= '9') {
            *reply_len = reply_str(reply, "\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'Y':
        if (len == 2 && hex_digit(l[1]) >= 0) {
            *reply_len = reply_str(reply, "\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 's':
        if (len == 5 && hex_field(l + 1, 4) >= 0) {
            *reply_len = reply_str(reply, "\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'V':
        if (len == 1) {
            *reply_len = reply_str(reply, "V1013\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'v':
        if (len == 1) {
            *reply_len = reply_str(reply, "v1013\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'N':
        if (len == 1) {
            *reply_len = reply_str(reply, "NPYFC\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'F':
        if (len == 1) {
            *reply_len = reply_str(reply, "F00\r");
            return FW_SLCAN_NONE;
        }
        break;
    case 'X':
    case 'Z':
    case 'M':
    case 'm':
        *reply_len = reply_str(reply, "\r");
        return FW_SLCAN_NONE;
    default:
        break;
    }
    s->errors++;
    reply[0] = BEL;
    *reply_len = 1;
    return FW_SLCAN_NONE;
}

int fw_slcan_feed(fw_slcan *s, uint8_t b, fc_can_frame *f, char reply[FW_SLCAN_REPLY], int *reply_len)
{
    *reply_len = 0;
    if (b == '\n') /* tolerate CR LF */
        return FW_SLCAN_NONE;
    if (b != CR) {
        if (s->len < FW_SLCAN_LINE)
            s->line[s->len++] = (char)b;
        else
            s->overflow = 1;
        return FW_SLCAN_NONE;
    }
    int r = FW_SLCAN_NONE;
    if (s->overflow) {
        s->errors++;
        reply[0] = BEL;
        *reply_len = 1;
    } else {
        r = execute(s, f, reply, reply_len);
    }
    s->len = 0;
    s->overflow = 0;
    return r;
}

static char *put_hex(char *p, uint32_t v, int digits)
{
    for (int i = digits - 1; i >= 0; i--)
        *p++ = "0123456789ABCDEF"[(v >> (4 * i)) & 0xFu];
    return p;
}

int fw_slcan_format(const fc_can_frame *f, char out[FW_SLCAN_LINE])
{
    if (f->id > 0x7FFu || f->dlc > FC_CAN_MAX_DATA)
        return -1;
    int code = -1;
    for (int c = 0; c < 16; c++)
        if (fd_len[c] == f->dlc)
            code = c;
    if (code < 0 || (!f->fd && code > 8))
        return -1;
    char *p = out;
    *p++ = f->fd ? 'b' : 't';
    p = put_hex(p, f->id, 3);
    p = put_hex(p, (uint32_t)code, 1);
    for (int i = 0; i < f->dlc; i++)
        p = put_hex(p, f->data[i], 2);
    *p++ = CR;
    return (int)(p - out);
}
