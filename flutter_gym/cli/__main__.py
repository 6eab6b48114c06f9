"""``python -m flutter_gym.cli``: the ``flutter-gym`` command."""

from . import main

raise SystemExit(main())
