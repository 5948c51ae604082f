"""Forward particle-steps per second of the 2D and 3D dam break (see sphjax/bench.py).

    python experiments/bench/run.py [--quick] [--cases 2d:20000,3d:50k] [--repeats 5]
"""
import sys

from sphjax.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
