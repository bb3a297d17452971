/* board_check.h — `hilbench board check SPEC`: open a board, wait for its heartbeat,
 * report build id, MAVLink version, link rate and what is wrong. Owner: the HIL
 * runner (branch link); board_check_stub.c stands in until it lands. */
#ifndef HILBENCH_BOARD_CHECK_H
#define HILBENCH_BOARD_CHECK_H

/* argv[0] is "check"; returns the process exit status. */
int board_check_main(int argc, char **argv);

#endif
