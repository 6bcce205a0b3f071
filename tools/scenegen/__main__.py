"""``python -m tools.scenegen``: rebuild the data scenes (see :mod:`tools.scenegen`)."""

from tools.scenegen.generate import main

raise SystemExit(main())
