# Runnable example programs (the rangepose CLI itself lives in cli/).
