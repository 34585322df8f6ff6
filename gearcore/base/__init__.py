"""The foundation every layer imports: errors, parameter declarations, shared choices, lazy
exports, progress and interrupt handling, and safe output files.  Nothing here imports
physics or any layer above."""
