"""``python -m doe.cli``: the same as the ``doe`` command."""

from doe.cli import main

main()
