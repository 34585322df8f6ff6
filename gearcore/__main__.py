import sys

from .app.cli import main

if __name__ == "__main__":  # not when a spawned worker process (Dask, multiprocessing) imports it
    sys.exit(main())
