/* uart_bridge.c — UART0 <-> pseudo-terminal or socket (see uart_bridge.h for why).
 *
 * The slave side stays open here so that the master never reads EIO while no client
 * has the pty open, and it is put in raw mode so that a client that sets no termios of
 * its own still gets the bytes unchanged. */
#include "uart_bridge.h"

#include <simavr/avr_uart.h>
#include <simavr/sim_io.h>

#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#define QUEUE_BYTES 65536u /* a power of two */

typedef struct byte_queue {
    uint8_t data[QUEUE_BYTES];
    uint32_t head, tail; /* free-running; head - tail bytes queued */
} byte_queue_t;

struct uart_bridge {
    avr_t *avr;
    avr_uart_t *uart;
    avr_irq_t *irq_input;
    int master_fd, slave_fd; /* slave_fd -1: master_fd is a socket */
    bool xon, host_gone;
    byte_queue_t to_avr, to_host;
    avr_cycle_count_t last_tx_cycle;
    uint64_t tx_dropped;
};

static uint32_t queue_len(const byte_queue_t *q) { return q->head - q->tail; }

static bool queue_put(byte_queue_t *q, uint8_t byte)
{
    if (queue_len(q) == QUEUE_BYTES)
        return false;
    q->data[q->head++ & (QUEUE_BYTES - 1)] = byte;
    return true;
}

static uint8_t queue_get(byte_queue_t *q) { return q->data[q->tail++ & (QUEUE_BYTES - 1)]; }

void uart_bridge_feed(uart_bridge_t *b)
{
    /* Raising INPUT can itself signal XOFF (FIFO full), which clears b->xon. */
    while (b->xon && queue_len(&b->to_avr) > 0)
        avr_raise_irq(b->irq_input, queue_get(&b->to_avr));
}

static void on_output(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    uart_bridge_t *b = param;
    b->last_tx_cycle = b->avr->cycle;
    if (!queue_put(&b->to_host, (uint8_t)value))
        b->tx_dropped++;
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)value;
    uart_bridge_t *b = param;
    b->xon = true;
    uart_bridge_feed(b);
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq; (void)value;
    ((uart_bridge_t *)param)->xon = false;
}

/* simavr has no ioctl for the FIFO level; the UART is found among the avr's io
 * modules, whose layout avr_uart.h publishes. */
static avr_uart_t *find_uart0(avr_t *avr)
{
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && strcmp(io->kind, "uart") == 0 && ((avr_uart_t *)io)->name == '0')
            return (avr_uart_t *)io;
    return NULL;
}

static int open_raw_pty(int *master, int *slave, char *path, size_t path_len)
{
    char name[256];
    if (openpty(master, slave, name, NULL, NULL) < 0)
        return -1;
    struct termios tio;
    if (tcgetattr(*slave, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(*slave, TCSANOW, &tio);
    }
    fcntl(*master, F_SETFL, fcntl(*master, F_GETFL) | O_NONBLOCK);
    fcntl(*master, F_SETFD, FD_CLOEXEC);
    fcntl(*slave, F_SETFD, FD_CLOEXEC);
    snprintf(path, path_len, "%s", name);
    return 0;
}

/* What both kinds share: UART0 found, its flags, the IRQ hooks. */
static uart_bridge_t *bridge_new(avr_t *avr)
{
    uart_bridge_t *b = calloc(1, sizeof *b);
    if (!b) {
        fprintf(stderr, "vboard: out of memory\n");
        return NULL;
    }
    b->avr = avr;
    b->master_fd = b->slave_fd = -1;
    b->uart = find_uart0(avr);
    if (!b->uart) {
        fprintf(stderr, "vboard: no UART0 on this MCU\n");
        free(b);
        return NULL;
    }
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);

    uint32_t base = AVR_IOCTL_UART_GETIRQ('0');
    b->irq_input = avr_io_getirq(avr, base, UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, base, UART_IRQ_OUTPUT), on_output, b);
    avr_irq_register_notify(avr_io_getirq(avr, base, UART_IRQ_OUT_XON), on_xon, b);
    avr_irq_register_notify(avr_io_getirq(avr, base, UART_IRQ_OUT_XOFF), on_xoff, b);
    b->xon = true;
    return b;
}

uart_bridge_t *uart_bridge_open(avr_t *avr, char *path_out, size_t path_len)
{
    int master, slave;
    if (open_raw_pty(&master, &slave, path_out, path_len) < 0) {
        fprintf(stderr, "vboard: cannot create a pty: %s\n", strerror(errno));
        return NULL;
    }
    uart_bridge_t *b = bridge_new(avr);
    if (!b) {
        close(master);
        close(slave);
        return NULL;
    }
    b->master_fd = master;
    b->slave_fd = slave;
    return b;
}

uart_bridge_t *uart_bridge_open_fd(avr_t *avr, int fd)
{
    int type = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_STREAM) {
        fprintf(stderr, "vboard: --link-fd %d is not a connected stream socket\n", fd);
        return NULL;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    fcntl(fd, F_SETFD, FD_CLOEXEC);
    uart_bridge_t *b = bridge_new(avr);
    if (!b) {
        close(fd);
        return NULL;
    }
    b->master_fd = fd;
    return b;
}

bool uart_bridge_host_gone(const uart_bridge_t *b) { return b->host_gone; }

void uart_bridge_close(uart_bridge_t *b)
{
    if (!b)
        return;
    close(b->master_fd);
    if (b->slave_fd >= 0)
        close(b->slave_fd);
    free(b);
}

int uart_bridge_master_fd(const uart_bridge_t *b) { return b->master_fd; }

int uart_bridge_read_host(uart_bridge_t *b)
{
    uint8_t buf[4096];
    uint32_t room = QUEUE_BYTES - queue_len(&b->to_avr);
    size_t want = room < sizeof buf ? room : sizeof buf;
    if (want == 0)
        return 0;
    ssize_t n = read(b->master_fd, buf, want);
    if (n == 0 && b->slave_fd < 0)
        b->host_gone = true; /* the socket's other end closed */
    if (n <= 0)
        return 0; /* EAGAIN, or EIO while no client: nothing to read */
    for (ssize_t i = 0; i < n; i++)
        queue_put(&b->to_avr, buf[i]);
    uart_bridge_feed(b);
    return (int)n;
}

void uart_bridge_flush_host(uart_bridge_t *b)
{
    while (queue_len(&b->to_host) > 0) {
        uint8_t buf[4096];
        uint32_t n = 0, tail = b->to_host.tail;
        while (n < sizeof buf && tail != b->to_host.head)
            buf[n++] = b->to_host.data[tail++ & (QUEUE_BYTES - 1)];
        ssize_t w = write(b->master_fd, buf, n);
        if (w < 0 && b->slave_fd < 0 && (errno == EPIPE || errno == ECONNRESET))
            b->host_gone = true;
        if (w <= 0) {
            if (w < 0 && errno != EAGAIN && errno != EIO && !b->host_gone)
                fprintf(stderr, "vboard: link write: %s\n", strerror(errno));
            /* Nobody is reading: drop rather than stall the simulation. */
            if (queue_len(&b->to_host) > QUEUE_BYTES / 2) {
                b->tx_dropped += queue_len(&b->to_host);
                b->to_host.tail = b->to_host.head;
            }
            return;
        }
        b->to_host.tail += (uint32_t)w;
    }
}

bool uart_bridge_input_room(const uart_bridge_t *b) { return queue_len(&b->to_avr) < QUEUE_BYTES; }

bool uart_bridge_input_pending(const uart_bridge_t *b)
{
    return queue_len(&b->to_avr) > 0 || b->uart->input.read != b->uart->input.write;
}

avr_cycle_count_t uart_bridge_last_tx_cycle(const uart_bridge_t *b) { return b->last_tx_cycle; }

uint64_t uart_bridge_tx_dropped(const uart_bridge_t *b) { return b->tx_dropped; }
