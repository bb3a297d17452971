/* uart0.h — USART0, the APM 2.6's USB port (through the 32U2) or its telemetry radio.
 *
 * Interrupt driven with ring buffers so that the main loop never waits on the wire:
 * the RX ISR stores each byte, the UDRE ISR sends the next one. The baud rate is
 * chosen like ArduPilot does (check_usb_mux): PA1 low means USB is connected
 * (HIL_USB_BAUD, 115200 unless make firmware USB_BAUD=N), high means the radio
 * (HIL_RADIO_BAUD, 57600 unless RADIO_BAUD=N), read at boot and again on every pass of
 * the main loop (uart0_check_usb), so that plugging or pulling the USB cable switches
 * the rate. A build with one rate for both (make firmware BAUD=N) does not read PA1.
 * Rates use U2X: UBRR 16 at 16 MHz is really 117,647 baud; one that is more than
 * 2.5 % off at 16 MHz does not compile (uart0.c says which rates work). */
#ifndef UART0_H
#define UART0_H

#include <stdbool.h>
#include <stdint.h>

#define UART0_RX_BYTES 256 /* a power of two: 21 ms at 115200, two HIL_SENSOR frames */
#define UART0_TX_BYTES 256

void uart0_init(void);
uint32_t uart0_baud(void);     /* the rate in use as the build names it (within 2.5 % of the real one) */
/* Re-reads the USB sense pin; on a change, restarts USART0 at the other rate (what was
 * queued either way is dropped). Costs a pin read when nothing changed. */
void uart0_check_usb(void);
int uart0_read(void);          /* next received byte, or -1 */
uint8_t uart0_tx_free(void);   /* bytes that can be queued without waiting */
/* Queues len bytes; if they do not fit, queues none and returns false, so a frame is
 * never sent in part. */
bool uart0_write(const uint8_t *buf, uint16_t len);
uint16_t uart0_rx_overruns(void); /* bytes lost because the RX ring was full */

#endif
