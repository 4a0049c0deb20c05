# Tests of roar::learners, one file per source file.
