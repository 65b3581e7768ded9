"""The ruin-and-recreate LNS heuristic (``solver="heuristic"``): see ``docs/design/lns.md``."""
