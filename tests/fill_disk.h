/* fill_disk.h — for the store's full-disk tests: fills the small file system a test
 * mounted (tmpfs) until it refuses, so the disk stays full for what follows. Only
 * ever called on a path inside such a mount. */
#ifndef HILBENCH_TEST_FILL_DISK_H
#define HILBENCH_TEST_FILL_DISK_H

#include <stdio.h>

static void fill_disk(const char *path)
{
    FILE *f = fopen(path, "ab");
    if (!f)
        return;
    static char block[4096];
    while (fwrite(block, 1, sizeof block, f) == sizeof block)
        ;
    fclose(f);
    f = fopen(path, "ab"); /* the last partial block, a byte at a time */
    while (f && fputc(0, f) != EOF && fflush(f) == 0)
        ;
    if (f)
        fclose(f);
}

#endif
