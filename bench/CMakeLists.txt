# Benchmarks; each program measures ROAR side by side with its baseline.
include(planning.cmake)
