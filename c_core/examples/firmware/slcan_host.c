/* slcan_host.c - fw_slcan on the host, for tests/test_pil.py: reads slcan
 * bytes on stdin, writes the replies, and every frame received echoed back as
 * the device would send it (fw_slcan_format), on stdout; "#closed\n" at C. */
#include <stdio.h>

#include "fw_slcan.h"

int main(void)
{
    fw_slcan s;
    setvbuf(stdout, NULL, _IONBF, 0); /* replies go out at once: the test talks to it */
    fw_slcan_init(&s);
    int c;
    while ((c = getchar()) != EOF) {
        fc_can_frame f;
        char reply[FW_SLCAN_REPLY], line[FW_SLCAN_LINE];
        int n;
        const int r = fw_slcan_feed(&s, (uint8_t)c, &f, reply, &n);
        fwrite(reply, 1, (size_t)n, stdout);
        if (r == FW_SLCAN_FRAME) {
            const int m = fw_slcan_format(&f, line);
            if (m > 0)
                fwrite(line, 1, (size_t)m, stdout);
        } else if (r == FW_SLCAN_CLOSED) {
            fputs("#closed\n", stdout);
        }
    }
    fprintf(stderr, "errors %u\n", (unsigned)s.errors);
    return 0;
}
