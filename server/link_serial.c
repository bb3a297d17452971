/* link_serial.c — the serial backends: libserialport for real devices, termios for
 * pseudo-terminals, and the port list for the board picker.
 *
 * libserialport opens and configures a real port (8N1, no flow control) but refuses
 * ptys (it looks the name up under /sys and needs TIOCMGET), so a pty — the virtual
 * board, socat — is opened with plain termios in raw mode (a rate without a B<rate>
 * constant through termios2, link_baud.c; a pty takes any). Either way the bytes then
 * move through the shared fd code in link.c, so "unplugged" means the same on both.
 * A port is claimed with TIOCEXCL and an exclusive flock: TIOCEXCL stops other
 * programs (but not root), the flock stops a second hilbench even as root. */
#include "link_internal.h"

#include <errno.h>
#include <fcntl.h>
#include <libserialport.h>
#include <stdio.h>
#include <string.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

/* UNIX98 pty slaves use majors 136..143 (Documentation/admin-guide/devices.txt). */
static bool is_pty_device(const char *path, const struct stat *st)
{
    unsigned maj = major(st->st_rdev);
    return strncmp(path, "/dev/pts/", 9) == 0 || (maj >= 136 && maj <= 143);
}

static void open_error(link_error_t *err, const char *path, int e)
{
    link_err_t kind = link_errno_open_kind(e);
    switch (kind) {
    case LINK_ERR_NO_DEVICE:
        link_set_error(NULL, err, kind, "no such device: %s (is the board plugged in?)", path);
        break;
    case LINK_ERR_PERMISSION:
        link_set_error(NULL, err, kind,
                       "permission denied opening %s: add your user to the dialout group "
                       "(sudo usermod -aG dialout $USER) and log in again", path);
        break;
    case LINK_ERR_BUSY:
        link_set_error(NULL, err, kind,
                       "port busy: %s is open in another program (a ground station, "
                       "another hilbench, ModemManager?)", path);
        break;
    case LINK_ERR_NOT_SERIAL:
        link_set_error(NULL, err, kind, "%s is not a serial device", path);
        break;
    default:
        link_set_error(NULL, err, kind, "cannot open %s: %s", path, strerror(e));
    }
}

/* Claim the port for this link alone. */
static int claim(int fd, const char *path, link_error_t *err)
{
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        open_error(err, path, errno == EWOULDBLOCK ? EBUSY : errno);
        return -1;
    }
    ioctl(fd, TIOCEXCL); /* best effort: a pty master may not allow it */
    return 0;
}

static speed_t termios_speed(int baud)
{
    static const struct { int baud; speed_t code; } table[] = {
        { 9600, B9600 },     { 19200, B19200 },   { 38400, B38400 },
        { 57600, B57600 },   { 115200, B115200 }, { 230400, B230400 },
        { 460800, B460800 }, { 500000, B500000 }, { 921600, B921600 },
        { 1000000, B1000000 }, { 2000000, B2000000 },
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (table[i].baud == baud)
            return table[i].code;
    return B0; /* none: link_set_custom_baud sets it */
}

/* The rate for a termios port: a standard one in tio, any other on the fd itself. */
static int set_termios_baud(int fd, struct termios *tio, int baud, const char *path,
                            link_error_t *err)
{
    speed_t code = termios_speed(baud);
    if (code != B0) {
        cfsetispeed(tio, code);
        cfsetospeed(tio, code);
    }
    if (tcsetattr(fd, TCSANOW, tio) != 0) {
        open_error(err, path, errno);
        return -1;
    }
    if (code == B0 && link_set_custom_baud(fd, baud) != 0) {
        link_set_error(NULL, err, LINK_ERR_IO, "cannot set %s to %d baud: %s (standard rates "
                       "work everywhere: 57600, 115200, 500000, ...)", path, baud, strerror(errno));
        return -1;
    }
    return 0;
}

static int open_termios(link_t *l, link_error_t *err)
{
    const char *path = l->spec.path;
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        open_error(err, path, errno);
        return -1;
    }
    struct termios tio;
    if (!isatty(fd) || tcgetattr(fd, &tio) != 0) {
        close(fd);
        open_error(err, path, ENOTTY);
        return -1;
    }
    if (claim(fd, path, err) != 0) {
        close(fd);
        return -1;
    }
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
    tio.c_iflag &= ~(IXON | IXOFF | IXANY);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (set_termios_baud(fd, &tio, l->spec.baud, path, err) != 0) {
        close(fd);
        return -1;
    }
    tcflush(fd, TCIOFLUSH);
    l->fd = fd;
    l->kind = LINK_KIND_PTY;
    l->ops = &link_fd_ops;
    return 0;
}

static void sp_close_link(link_t *l)
{
    if (l->sp) {
        sp_close(l->sp);
        sp_free_port(l->sp);
        l->sp = NULL;
    }
    l->fd = -1;
}

static const link_ops_t *serial_ops(void)
{
    static link_ops_t ops;
    ops = link_fd_ops;
    ops.close = sp_close_link;
    return &ops;
}

static int configure(struct sp_port *sp, int baud)
{
    if (sp_set_baudrate(sp, baud) != SP_OK || sp_set_bits(sp, 8) != SP_OK ||
        sp_set_parity(sp, SP_PARITY_NONE) != SP_OK || sp_set_stopbits(sp, 1) != SP_OK ||
        sp_set_flowcontrol(sp, SP_FLOWCONTROL_NONE) != SP_OK)
        return -1;
    return 0;
}

static int open_libserialport(link_t *l, struct sp_port *sp, link_error_t *err)
{
    const char *path = l->spec.path;
    if (sp_open(sp, SP_MODE_READ_WRITE) != SP_OK) {
        int e = sp_last_error_code();
        sp_free_port(sp);
        open_error(err, path, e ? e : EIO);
        return -1;
    }
    if (configure(sp, l->spec.baud) != SP_OK) {
        char *m = sp_last_error_message();
        link_set_error(NULL, err, LINK_ERR_IO, "cannot set %s to %d baud 8N1: %s", path,
                       l->spec.baud, m ? m : "unknown error");
        sp_free_error_message(m);
        sp_close(sp);
        sp_free_port(sp);
        return -1;
    }
    int fd = -1;
    sp_get_port_handle(sp, &fd);
    if (claim(fd, path, err) != 0) {
        sp_close(sp);
        sp_free_port(sp);
        return -1;
    }
    l->sp = sp;
    l->fd = fd;
    l->kind = LINK_KIND_SERIAL;
    l->ops = serial_ops();
    return 0;
}

int link_serial_open(link_t *l, link_error_t *err)
{
    const char *path = l->spec.path;
    struct stat st;
    if (stat(path, &st) != 0) {
        open_error(err, path, errno);
        return -1;
    }
    if (!S_ISCHR(st.st_mode)) {
        open_error(err, path, ENOTTY);
        return -1;
    }
    if (is_pty_device(path, &st))
        return open_termios(l, err);
    struct sp_port *sp = NULL;
    if (sp_get_port_by_name(path, &sp) != SP_OK)
        return open_termios(l, err); /* a tty libserialport does not know: try termios */
    return open_libserialport(l, sp, err);
}

int link_list_ports(link_port_info_t *out, int max, link_error_t *err)
{
    struct sp_port **ports = NULL;
    if (sp_list_ports(&ports) != SP_OK) {
        char *m = sp_last_error_message();
        link_set_error(NULL, err, LINK_ERR_IO, "cannot list serial ports: %s",
                       m ? m : "unknown error");
        sp_free_error_message(m);
        return -1;
    }
    int n = 0;
    for (; ports[n]; n++) {
        if (n >= max)
            continue;
        link_port_info_t *p = &out[n];
        const char *name = sp_get_port_name(ports[n]);
        const char *desc = sp_get_port_description(ports[n]);
        snprintf(p->name, sizeof p->name, "%s", name ? name : "");
        snprintf(p->description, sizeof p->description, "%s", desc ? desc : "");
        p->usb_vid = p->usb_pid = -1;
        if (sp_get_port_transport(ports[n]) == SP_TRANSPORT_USB)
            sp_get_port_usb_vid_pid(ports[n], &p->usb_vid, &p->usb_pid);
    }
    sp_free_port_list(ports);
    return n;
}
