# Benchmarks; each program measures ROAR side by side with its baseline.
include(execution.cmake)
