include(tests.cmake OPTIONAL)
