/* crash_fw.c — a firmware that stops on purpose (sleep with interrupts off, which
 * simavr treats as the end of the program), to test that the vboard notices a dead
 * firmware, says why and exits instead of hanging. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

int main(void)
{
    UCSR0B = _BV(TXEN0);
    cli();
    sleep_enable();
    sleep_cpu();
    for (;;) {
    }
}
