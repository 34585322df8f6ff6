"""FMI tooling: the FMU builder (build.py), the FMPy co-simulation master and the FMU face of
a system (master.py), the SSP and OSP exports (ssp.py, osp.py), and the pythonfmu slave
scripts the FMUs run (slaves/, package data)."""
