/* link_baud.c — a serial rate that has no B<rate> constant, set through termios2.
 *
 * The termios backend (ptys, and ttys libserialport does not know) sets the usual
 * rates with cfsetspeed; any other rate a spec asks for (serial:PATH@123457) is set
 * exactly with Linux's TCSETS2 and BOTHER, the way libserialport does it for real
 * ports, instead of silently becoming some standard rate. Its own file because
 * <asm/termbits.h> and glibc's <termios.h> define the same names. */
#include <asm/termbits.h>
#include <errno.h>
#include <sys/ioctl.h>

#include "link_internal.h"

int link_set_custom_baud(int fd, int baud)
{
    struct termios2 tio;
    if (ioctl(fd, TCGETS2, &tio) != 0)
        return -1;
    tio.c_cflag &= ~(tcflag_t)(CBAUD | (CBAUD << IBSHIFT));
    tio.c_cflag |= BOTHER | (BOTHER << IBSHIFT);
    tio.c_ispeed = tio.c_ospeed = (speed_t)baud;
    if (ioctl(fd, TCSETS2, &tio) != 0)
        return -1;
    /* a driver may round the rate or ignore BOTHER: read back what it took */
    if (ioctl(fd, TCGETS2, &tio) != 0)
        return -1;
    if (tio.c_ospeed != (speed_t)baud) {
        errno = EINVAL;
        return -1;
    }
    return 0;
}
