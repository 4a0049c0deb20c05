#include "roar_testing.h"
