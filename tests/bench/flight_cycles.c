/* flight_cycles.c — cycles per flight_step on a simulated ATmega2560, stage by stage.
 *
 * Loads build/bench/flight_cycles.elf (flight_cycles_avr.c and the flight code built
 * with avr-gcc -Os) into simavr and stamps every write to GPIOR0, the stage marker,
 * with the exact cycle count. Prints the median and the maximum over the armed frames
 * for each stage, flight_step in all and flight_tick, and checks the budget of
 * 40,000 cycles per flight_step. Usage: flight_cycles [ELF], by default
 * build/bench/flight_cycles.elf (run from the top of the tree, as make does). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_io.h>

#define GPIOR0_ADDR 0x3E
#define GPIOR1_ADDR 0x4A
#define GPIOR2_ADDR 0x4B
#define MAX_FRAMES 400
#define BUDGET_CYCLES 40000

typedef struct bench {
    avr_cycle_count_t mark[6]; /* stage 0..4, tick start */
    unsigned long stage[MAX_FRAMES][4], total[MAX_FRAMES], tick[MAX_FRAMES];
    int frames, armed_from;
    int done, paths;
} bench_t;

static void on_gpior0(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    bench_t *b = param;
    avr->data[addr] = v;
    if (v <= 4) {
        b->mark[v] = avr->cycle;
        if (v == 4 && b->frames < MAX_FRAMES) {
            for (int i = 0; i < 4; i++)
                b->stage[b->frames][i] = (unsigned long)(b->mark[i + 1] - b->mark[i]);
            b->total[b->frames] = (unsigned long)(b->mark[4] - b->mark[0]);
        }
    } else if (v == 0xF0) {
        b->mark[5] = avr->cycle;
    } else if (v == 0xF1 && b->frames < MAX_FRAMES) {
        b->tick[b->frames] = (unsigned long)(avr->cycle - b->mark[5]);
        b->frames++;
    } else if (v == 0xFF) {
        b->done = 1;
    }
}

static void on_gpior1(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    bench_t *b = param;
    avr->data[addr] = v;
    if (v && b->armed_from < 0)
        b->armed_from = b->frames;
}

static void on_gpior2(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    bench_t *b = param;
    avr->data[addr] = v;
    b->paths = v;
}

static int cmp_ul(const void *a, const void *b)
{
    unsigned long x = *(const unsigned long *)a, y = *(const unsigned long *)b;
    return (x > y) - (x < y);
}

static void stats(unsigned long *v, int n, unsigned long *median, unsigned long *max)
{
    qsort(v, (size_t)n, sizeof *v, cmp_ul);
    *median = v[n / 2];
    *max = v[n - 1];
}

int main(int argc, char **argv)
{
    if (argc > 2) {
        fprintf(stderr, "usage: %s [FLIGHT_CYCLES_ELF]\n", argv[0]);
        return 2;
    }
    const char *elf = argc == 2 ? argv[1] : "build/bench/flight_cycles.elf";
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "flight_cycles: cannot read %s\n", elf);
        return 2;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        fprintf(stderr, "flight_cycles: simavr has no atmega2560\n");
        return 2;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    static bench_t b;
    b.armed_from = -1;
    avr_register_io_write(avr, GPIOR0_ADDR, on_gpior0, &b);
    avr_register_io_write(avr, GPIOR1_ADDR, on_gpior1, &b);
    avr_register_io_write(avr, GPIOR2_ADDR, on_gpior2, &b);
    for (long i = 0; !b.done && i < 400000000L; i++) {
        int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed) {
            fprintf(stderr, "flight_cycles: the AVR stopped (state %d) at pc 0x%x\n", st,
                    (unsigned)avr->pc);
            break;
        }
    }
    if (!b.done || b.armed_from < 0 || b.frames - b.armed_from < 10) {
        fprintf(stderr, "flight_cycles: bench did not finish (frames %d, armed from %d, "
                "pc 0x%x)\n", b.frames, b.armed_from, (unsigned)avr->pc);
        printf("0 passed, 1 failed\n");
        return 1;
    }
    /* the armed frames only, after the arming step */
    int from = b.armed_from + 1, n = b.frames - from;
    static const char *names[4] = {"estimate", "control", "mix", "supervise"};
    static unsigned long col[MAX_FRAMES];
    unsigned long med, max;
    printf("flight code on atmega2560 @ 16 MHz, avr-gcc -Os, %d armed frames (alt hold)\n", n);
    for (int s = 0; s < 4; s++) {
        for (int i = 0; i < n; i++)
            col[i] = b.stage[from + i][s];
        stats(col, n, &med, &max);
        printf("  %-10s median %6lu cycles  max %6lu\n", names[s], med, max);
    }
    for (int i = 0; i < n; i++)
        col[i] = b.total[from + i];
    stats(col, n, &med, &max);
    unsigned long total_max = max;
    printf("  %-10s median %6lu cycles  max %6lu  (%.2f ms at 16 MHz)\n", "flight_step",
           med, max, (double)med / 16000.0);
    for (int i = 0; i < n; i++)
        col[i] = b.tick[from + i];
    stats(col, n, &med, &max);
    printf("  %-10s median %6lu cycles  max %6lu\n", "tick", med, max);
    int ok = total_max <= BUDGET_CYCLES;
    printf("flight_step max %lu <= %d: %s\n", total_max, BUDGET_CYCLES, ok ? "ok" : "OVER");
    static const char *paths[7] = {"parameter set/get", "parameter range check", "disarm",
                                   "motor test", "failsafe", "arming refused without stream",
                                   "level calibration"};
    int passed = ok, failed = !ok;
    for (int i = 0; i < 7; i++) {
        int good = (b.paths >> i) & 1;
        if (!good)
            printf("FAIL on the AVR: %s\n", paths[i]);
        passed += good;
        failed += !good;
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
