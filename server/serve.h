/* serve.h — `hilbench serve ...`, the HTTP daemon (server/serve.c, the web area). */
#ifndef HILBENCH_SERVE_H
#define HILBENCH_SERVE_H

/* argv[0] is "serve"; returns the process exit status. */
int serve_main(int argc, char **argv);

#endif
