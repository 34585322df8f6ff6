"""The user-facing top: the ``gearcosim`` command line, the HTML report and its plots, the
finite-element studies and the generated parameter reference."""
