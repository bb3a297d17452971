/* uart0.c — interrupt-driven USART0 (see uart0.h). */
#include "uart0.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "profile.h"
#include <util/atomic.h>

static volatile uint8_t rx_buf[UART0_RX_BYTES], tx_buf[UART0_TX_BYTES];
static volatile uint8_t rx_head, rx_tail, tx_head, tx_tail; /* 8 bits: 256-byte rings */
static volatile uint16_t rx_overruns;
static uint32_t baud_nominal;

#if UART0_RX_BYTES != 256 || UART0_TX_BYTES != 256
#error "the ring indices are uint8_t and wrap at 256"
#endif

#ifndef HIL_BAUD
static uint8_t usb_sense; /* PINA & PA1 as last seen: 0 USB, else the radio */
#endif

static uint32_t choose_baud(void)
{
#ifdef HIL_BAUD
    return HIL_BAUD;
#else
    DDRA &= (uint8_t)~_BV(PA1);   /* input, no pull-up, as ArduPilot's APM2 HAL */
    usb_sense = PINA & _BV(PA1);
    return usb_sense ? 57600u : 115200u;
#endif
}

/* (Re)starts USART0 at baud_nominal with empty rings: bytes queued for the other
 * rate would arrive as garbage at this one. */
static void start(void)
{
    /* Arduino's rounding with U2X: 115200 -> 16, 57600 -> 34, 500000 -> 3. */
    uint16_t ubrr = (uint16_t)((F_CPU / 4u / baud_nominal - 1u) / 2u);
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
    baud_nominal = choose_baud();
    start();
}

void uart0_check_usb(void)
{
#ifndef HIL_BAUD
    uint8_t now = PINA & _BV(PA1);
    if (now == usb_sense)
        return;
    usb_sense = now;
    baud_nominal = now ? 57600u : 115200u;
    start();
#endif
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
