# mk/link.mk — the link area: transports (server/link*.c) and the HIL runner.
# Unit tests tests/unit/test_link*.c are discovered by the top-level Makefile; this
# fragment adds the header they share as a prerequisite.

$(filter $(BUILD)/tests/test_link%,$(UNIT_BINS)): tests/unit/test_link_stream.h

# The MAVLink peer the HIL tests put behind tcp: (the host flight code + our codec).
$(BUILD)/tests/hil_peer: tests/integration/hil_peer.c $(HOST_LIB)
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $< $(HOST_LIB) $(HOST_LIBS) -o $@
