/* clock.h — microseconds and milliseconds since boot, from Timer5.
 *
 * Timer5 is free on the APM 2.6's motor outputs (Timers 1 and 4 drive CH1-CH4) and
 * runs at 2 MHz (prescaler 8); its overflow every 32.768 ms extends it to 32 bits of
 * microseconds (wraps after 71 minutes: compare times by unsigned difference). The
 * flight code never reads this clock: it runs on the sensor frame's time. The clock
 * only paces the heartbeat and watches for the sensor stream stopping. */
#ifndef CLOCK_H
#define CLOCK_H

#include <stdint.h>

void clock_init(void);
uint32_t clock_us(void);
uint32_t clock_ms(void);

#endif
