/* temporary HAL smoke test: echoes UART bytes, sets CH1 from them */
#include "clock.h"
#include "pwm.h"
#include "uart0.h"
#include <avr/interrupt.h>
int main(void)
{
    uart0_init(); clock_init(); pwm_init(); sei();
    uint32_t last = clock_ms();
    for (;;) {
        int c = uart0_read();
        if (c >= 0) { uint8_t b = (uint8_t)c; uart0_write(&b, 1); pwm_write_us(0, (uint16_t)(1000 + 4 * b)); }
        if (clock_ms() - last >= 1000) { last += 1000; uart0_write((const uint8_t *)"tick\n", 5); }
    }
}
