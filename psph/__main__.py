from psph.cli import main

raise SystemExit(main(prog="python -m psph"))
