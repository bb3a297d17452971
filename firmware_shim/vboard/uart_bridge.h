/* uart_bridge.h — UART0 of the simulated ATmega2560 <-> a pseudo-terminal, or a
 * stream socket the parent handed over (--link-fd).
 *
 * Written here rather than using simavr's uart_pty part, which uses a fixed /tmp path
 * and can hang on stop. Bytes from the host wait in a queue and are fed to the UART
 * only while it signals XON (its input FIFO holds 64 bytes), so simavr times them at
 * the configured baud rate. Bytes the firmware sends are queued and written to the
 * pty master without blocking; if nobody reads them they are dropped, as on a wire.
 * The socket is for the server's own virtual board: a pty passes every byte through a
 * kernel worker thread of ordinary priority, which a loaded machine delays by tens of
 * milliseconds (long enough for the firmware's 100 ms failsafe), a socket does not. */
#ifndef UART_BRIDGE_H
#define UART_BRIDGE_H

#include <simavr/sim_avr.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct uart_bridge uart_bridge_t;

/* Creates the pty, connects to UART0 and clears POLL_SLEEP and STDIO. */
uart_bridge_t *uart_bridge_open(avr_t *avr, char *path_out, size_t path_len);
/* The same on fd, a connected stream socket, instead of a pty (owned from here on). */
uart_bridge_t *uart_bridge_open_fd(avr_t *avr, int fd);
/* The socket's other end closed (never true for a pty: no client is not an end). */
bool uart_bridge_host_gone(const uart_bridge_t *b);
void uart_bridge_close(uart_bridge_t *b);
int uart_bridge_master_fd(const uart_bridge_t *b);

/* Reads what the host wrote into the input queue; returns bytes read, 0 when none. */
int uart_bridge_read_host(uart_bridge_t *b);
/* Writes what the firmware sent to the pty; never blocks. */
void uart_bridge_flush_host(uart_bridge_t *b);

/* Whether the input queue can take more of what the host writes. */
bool uart_bridge_input_room(const uart_bridge_t *b);
/* Input still to be processed: queued here or waiting in the UART's FIFO. */
bool uart_bridge_input_pending(const uart_bridge_t *b);
/* Cycle of the last byte the firmware sent, 0 if none yet. */
avr_cycle_count_t uart_bridge_last_tx_cycle(const uart_bridge_t *b);
/* Feeds queued input while the UART accepts it (call after new input arrived). */
void uart_bridge_feed(uart_bridge_t *b);

uint64_t uart_bridge_tx_dropped(const uart_bridge_t *b);

#endif
