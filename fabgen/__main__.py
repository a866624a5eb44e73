"""``python -m fabgen``."""

from .cli import main

main()
