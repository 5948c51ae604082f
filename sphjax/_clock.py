"""When ``import sphjax`` began (time.perf_counter), for the run summary's import time."""
import time

IMPORT_STARTED = time.perf_counter()
