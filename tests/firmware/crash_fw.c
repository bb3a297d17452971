/* crash_fw.c — firmwares that end on purpose, to test that the vboard notices a dead
 * firmware, says why and exits instead of hanging. Built three ways (mk/firmware.mk):
 *   (default)     sleep with interrupts off, which simavr treats as the end (cpu_Done)
 *   CRASH_WRITE   a store past the end of SRAM, which simavr calls a crash
 *   CRASH_JUMP    a jump past the end of the program, into erased flash and beyond */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>

int main(void)
{
    UCSR0B = _BV(TXEN0);
#if defined(CRASH_WRITE)
    *(volatile uint8_t *)(RAMEND + 0x100) = 0x42; /* no SRAM there: 0x2200 on the 2560 */
#elif defined(CRASH_JUMP)
    ((void (*)(void))0x1F000u)(); /* a word address past the code, near the end of flash */
#else
    cli();
    sleep_enable();
    sleep_cpu();
#endif
    for (;;) {
    }
}
