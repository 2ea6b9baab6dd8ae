# Core library suites (added below).
