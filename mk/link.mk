# mk/link.mk — the link area: transports (server/link*.c) and the HIL runner.
# Unit tests tests/unit/test_link*.c are discovered by the top-level Makefile; this
# fragment adds the header they share as a prerequisite.

$(filter $(BUILD)/tests/test_link%,$(UNIT_BINS)): tests/unit/test_link_stream.h
