/* board_check.h — `hilbench board check SPEC`: open a board, wait for its heartbeat,
 * report build id, MAVLink version, link rate and what is wrong, with a hint chosen
 * by the link kind (serial: cable, permissions, busy port; tcp: host, bridge, port).
 * Implemented in board_check.c. */
#ifndef HILBENCH_BOARD_CHECK_H
#define HILBENCH_BOARD_CHECK_H

/* argv[0] is "check"; returns the process exit status. */
int board_check_main(int argc, char **argv);

#endif
