/* uart_bridge.h — UART0 of the simulated ATmega2560 <-> a pseudo-terminal.
 *
 * Written here rather than using simavr's uart_pty part, which uses a fixed /tmp path
 * and can hang on stop. Bytes from the host wait in a queue and are fed to the UART
 * only while it signals XON (its input FIFO holds 64 bytes), so simavr times them at
 * the configured baud rate. Bytes the firmware sends are queued and written to the
 * pty master without blocking; if nobody reads them they are dropped, as on a wire. */
#ifndef UART_BRIDGE_H
#define UART_BRIDGE_H

#include <simavr/sim_avr.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct uart_bridge uart_bridge_t;

/* Creates the pty, connects to UART0 and clears POLL_SLEEP and STDIO. */
uart_bridge_t *uart_bridge_open(avr_t *avr, char *path_out, size_t path_len);
void uart_bridge_close(uart_bridge_t *b);
int uart_bridge_master_fd(const uart_bridge_t *b);

/* Reads what the host wrote into the input queue; returns bytes read, 0 when none. */
int uart_bridge_read_host(uart_bridge_t *b);
/* Writes what the firmware sent to the pty; never blocks. */
void uart_bridge_flush_host(uart_bridge_t *b);

/* Input still to be processed: queued here or waiting in the UART's FIFO. */
bool uart_bridge_input_pending(const uart_bridge_t *b);
/* Cycle of the last byte the firmware sent, 0 if none yet. */
avr_cycle_count_t uart_bridge_last_tx_cycle(const uart_bridge_t *b);
/* Feeds queued input while the UART accepts it (call after new input arrived). */
void uart_bridge_feed(uart_bridge_t *b);

uint64_t uart_bridge_tx_dropped(const uart_bridge_t *b);

#endif
