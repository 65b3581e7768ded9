"""The exact CP-SAT engine (``solver="cpsat"``): see ``docs/design/cpsat.md``."""
