/* test_link_baud.c — the termios backend sets the rate a spec asks for, exactly.
 *
 * A pty opened as serial:PATH@RATE must end up at RATE, read back with TCGETS2: a
 * standard rate (57600) through cfsetspeed, an odd one (123457, 250000, 31250) through
 * termios2 (link_baud.c) rather than some fallback. Its own file: <asm/termbits.h>,
 * which has TCGETS2, cannot share one with glibc's <termios.h>. */
#include <asm/termbits.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "check.h"
#include "link.h"

static void check_rate(int baud)
{
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    char name[128], spec[200];
    CHECK(m >= 0 && grantpt(m) == 0 && unlockpt(m) == 0 && ptsname_r(m, name, sizeof name) == 0,
          "a pty pair");
    snprintf(spec, sizeof spec, "serial:%s@%d", name, baud);
    link_error_t e;
    link_t *l = link_open(spec, 0, &e);
    CHECK(l != NULL, "open %s: %s", spec, l ? "" : e.msg);
    if (l) {
        struct termios2 tio;
        CHECK(ioctl(link_fd(l), TCGETS2, &tio) == 0, "TCGETS2 on %s", name);
        CHECK(tio.c_ospeed == (speed_t)baud && tio.c_ispeed == (speed_t)baud,
              "%s: out %u, in %u baud", spec, (unsigned)tio.c_ospeed, (unsigned)tio.c_ispeed);
        link_close(l);
    }
    close(m);
}

int main(void)
{
    check_rate(57600);
    check_rate(115200);
    check_rate(123457);
    check_rate(250000);
    check_rate(31250);
    return check_summary();
}
