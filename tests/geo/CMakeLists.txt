# SDK geodesy and time tests
