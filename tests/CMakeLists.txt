# Cross-layer tests: the paper's experiment end to end, in process.
a3p_add_test(corridor_test SOURCES corridor_test.cc domains_test.cc LIBS a3p::experiment LABELS e2e)
