/* version.h — the server's version, from `git describe` at build time (mk/exp.mk). */
#ifndef HILBENCH_VERSION_H
#define HILBENCH_VERSION_H

const char *hilbench_version(void);

#endif
