# SDK physics tests
