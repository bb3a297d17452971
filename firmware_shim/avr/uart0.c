/* uart0.c — interrupt-driven USART0 (see uart0.h). */
#include "uart0.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "profile.h"
#include <util/atomic.h>

/* The two link rates (make firmware USB_BAUD=N RADIO_BAUD=N, or BAUD=N for both):
 * ArduPilot's unless the build says otherwise. */
#ifndef HIL_USB_BAUD
#define HIL_USB_BAUD 115200UL
#endif
#ifndef HIL_RADIO_BAUD
#define HIL_RADIO_BAUD 57600UL
#endif

/* With U2X the USART runs F_CPU / (8 (UBRR + 1)), UBRR 12 bits, rounded as Arduino
 * does (115200 -> 16, 57600 -> 34, 500000 -> 3). A rate is refused when UBRR does not
 * fit or the real rate is more than 2.5 % off the one asked for: 115200 is really
 * 117,647 (+2.1 %, as ArduPilot runs it; the USB bridge chip makes the same), 230400
 * would be -3.5 %, 921600 really 1,000,000 (+8.5 %), 300 needs UBRR 6666. */
#define UART0_UBRR(baud) ((F_CPU / 4u / (baud) - 1u) / 2u)
#define UART0_CLOCKS(baud) (8u * (UART0_UBRR(baud) + 1u) * (baud)) /* F_CPU if exact */
#define UART0_OFF(baud) \
    (UART0_CLOCKS(baud) > F_CPU ? UART0_CLOCKS(baud) - F_CPU : F_CPU - UART0_CLOCKS(baud))
#define UART0_BAUD_BAD(baud) \
    ((baud) < 1u || (baud) > F_CPU / 8u || UART0_UBRR(baud) > 4095u || \
     40u * UART0_OFF(baud) > UART0_CLOCKS(baud))
#if UART0_BAUD_BAD(HIL_USB_BAUD)
#error "USB_BAUD (or BAUD) is not a rate USART0 makes within 2.5 % at 16 MHz; \
these are: 600 1200 2400 4800 9600 14400 19200 28800 38400 57600 76800 115200 \
250000 500000 1000000 2000000 (not 300 230400 460800 921600)"
#endif
#if UART0_BAUD_BAD(HIL_RADIO_BAUD)
#error "RADIO_BAUD (or BAUD) is not a rate USART0 makes within 2.5 % at 16 MHz; \
these are: 600 1200 2400 4800 9600 14400 19200 28800 38400 57600 76800 115200 \
250000 500000 1000000 2000000 (not 300 230400 460800 921600)"
#endif

/* One rate for both: PA1 is not read (a BAUD=N build), as nothing would change. */
#define UART0_SENSE (HIL_USB_BAUD != HIL_RADIO_BAUD)

static volatile uint8_t rx_buf[UART0_RX_BYTES], tx_buf[UART0_TX_BYTES];
static volatile uint8_t rx_head, rx_tail, tx_head, tx_tail; /* 8 bits: 256-byte rings */
static volatile uint16_t rx_overruns;
static uint32_t baud_nominal;
static uint8_t usb_sense; /* PINA & PA1 as last seen: 0 USB, else the radio */

#if UART0_RX_BYTES != 256 || UART0_TX_BYTES != 256
#error "the ring indices are uint8_t and wrap at 256"
#endif

/* (Re)starts USART0 at the rate for usb_sense with empty rings: bytes queued for the
 * other rate would arrive as garbage at this one. */
static void start(void)
{
    uint16_t ubrr = usb_sense ? UART0_UBRR(HIL_RADIO_BAUD) : UART0_UBRR(HIL_USB_BAUD);
    baud_nominal = usb_sense ? HIL_RADIO_BAUD : HIL_USB_BAUD;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        UCSR0B = 0;
        rx_head = rx_tail = tx_head = tx_tail = 0;
        /* U2X and the frame format before UBRR, and UBRR0L last: simavr computes its
         * byte time when UBRR0L is written and would otherwise time every byte without
         * U2X, at half the speed. The chip does not care about the order. */
        UCSR0A = _BV(U2X0);
        UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
        UBRR0H = (uint8_t)(ubrr >> 8);
        UBRR0L = (uint8_t)ubrr;
        UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    }
}

void uart0_init(void)
{
    /* RX0's pull-up, as ArduPilot's APM2 HAL sets it: the telemetry side with no radio
     * leaves the line floating, and coupling then reads the board's own TX as input */
    PORTE |= _BV(PE0);
    if (UART0_SENSE) {
        DDRA &= (uint8_t)~_BV(PA1); /* input, no pull-up, as ArduPilot's APM2 HAL */
        usb_sense = PINA & _BV(PA1);
    }
    start();
}

void uart0_check_usb(void)
{
    if (!UART0_SENSE)
        return;
    uint8_t now = PINA & _BV(PA1);
    if (now == usb_sense)
        return;
    usb_sense = now;
    start();
}

uint32_t uart0_baud(void) { return baud_nominal; }

ISR(USART0_RX_vect)
{
    PROF_ISR_ENTER();
    uint8_t byte = UDR0;
    uint8_t next = (uint8_t)(rx_head + 1);
    if (next == rx_tail) {
        rx_overruns++;
        PROF_ISR_EXIT();
        return;
    }
    rx_buf[rx_head] = byte;
    rx_head = next;
    PROF_ISR_EXIT();
}

ISR(USART0_UDRE_vect)
{
    PROF_ISR_ENTER();
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        PROF_ISR_EXIT();
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)(tx_tail + 1);
    PROF_ISR_EXIT();
}

int uart0_read(void)
{
    if (rx_head == rx_tail)
        return -1;
    uint8_t byte = rx_buf[rx_tail];
    rx_tail = (uint8_t)(rx_tail + 1);
    return byte;
}

uint8_t uart0_tx_free(void)
{
    return (uint8_t)(UART0_TX_BYTES - 1 - (uint8_t)(tx_head - tx_tail));
}

bool uart0_write(const uint8_t *buf, uint16_t len)
{
    if (len > uart0_tx_free())
        return false;
    for (uint16_t i = 0; i < len; i++) {
        tx_buf[tx_head] = buf[i];
        tx_head = (uint8_t)(tx_head + 1);
    }
    UCSR0B |= _BV(UDRIE0);
    return true;
}

uint16_t uart0_rx_overruns(void)
{
    uint16_t n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { n = rx_overruns; }
    return n;
}
