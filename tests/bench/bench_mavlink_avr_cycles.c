/* bench_mavlink_avr_cycles.c — exact AVR cycle counts of the codec's hot paths.
 *
 * Loads build/avr/codec_cycles.elf into simavr (ATmega2560, 16 MHz), records the
 * cycle counter each time the program writes a marker to GPIOR0, and prints cycles
 * per encoded or parsed+decoded frame for HIL_SENSOR and SERVO_OUTPUT_RAW, with what
 * that costs at the link's byte rate. simavr's cycle counting is exact and
 * repeatable, so one run is the figure. */
#include <stdio.h>
#include <stdlib.h>

#include <sim_avr.h>
#include <sim_elf.h>

#define REPS 100
#define GPIOR0_ADDR 0x3E /* data-space address of GPIOR0 on the ATmega2560 */

static avr_cycle_count_t marks[16];
static int n_marks;

static void on_marker(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr;
    (void)param;
    if (v < 16 && n_marks < 16) {
        marks[v] = avr->cycle;
        n_marks++;
    }
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "build/avr/codec_cycles.elf";
    static elf_firmware_t fw;
    if (elf_read_firmware(path, &fw)) {
        fprintf(stderr, "cannot read %s\n", path);
        return 1;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega2560");
    if (!avr)
        return 1;
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr_register_io_write(avr, GPIOR0_ADDR, on_marker, NULL);
    int state = cpu_Running;
    for (long i = 0; i < 200000000L && state != cpu_Done && state != cpu_Crashed; i++) {
        state = avr_run(avr);
        if (avr->state == cpu_Sleeping && n_marks >= 7)
            break;
    }
    if (n_marks < 7) {
        fprintf(stderr, "program did not reach its markers (%d)\n", n_marks);
        return 1;
    }
    double byte_cycles = 16e6 / 11765.0; /* one byte time on the 117,647 baud link */
    double enc_s = (double)(marks[2] - marks[1]) / REPS, dec_s = (double)(marks[4] - marks[3]) / REPS;
    double enc_o = (double)(marks[5] - marks[4]) / REPS, dec_o = (double)(marks[7] - marks[6]) / REPS;
    printf("codec AVR cycles: encode HIL_SENSOR v1 %.0f (%.0f us), parse+decode HIL_SENSOR v1 %.0f "
           "(%.0f us, %.0f per byte; a byte arrives every %.0f)\n",
           enc_s, enc_s / 16, dec_s, dec_s / 16, dec_s / 72, byte_cycles);
    printf("codec AVR cycles: encode SERVO_OUTPUT_RAW v1 %.0f (%.0f us), parse+decode "
           "SERVO_OUTPUT_RAW v1 %.0f (%.0f us)\n",
           enc_o, enc_o / 16, dec_o, dec_o / 16);
    return 0;
}
