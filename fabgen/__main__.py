"""``python -m fabgen``."""

from .cli import main

if __name__ == "__main__":  # a spawned worker process imports this module as ``__mp_main__``
    main()
