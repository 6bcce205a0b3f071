"""Generator of the built-in data scenes ``paper`` and ``fixture`` (not installed, not run time).

weldpath ships the output of this generator as package data, ``src/weldpath/scenes/data/``
(STL meshes and ``joints.csv``); at run time the scenes are only loaded from there
(:mod:`weldpath.scenes`). The generator is deterministic, so the shipped files are exactly a
fresh run (``tests/scenes/test_scene_generate.py`` checks this). Rebuild them from the
repository root, with weldpath importable (an editable install or ``PYTHONPATH=src``)::

    python -m tools.scenegen                        # rewrite src/weldpath/scenes/data
    python -m tools.scenegen --out DIR              # or write elsewhere
    python -m tools.scenegen --pictures docs/img    # also redraw the pictures (biw too)
    python -m tools.scenegen --report               # print the constraint measurements

Modules: :mod:`~tools.scenegen.part` (the paper's part around the Table 1 joints),
:mod:`~tools.scenegen.fixture` (clamps, supports, a pin), :mod:`~tools.scenegen.geometry`
(ribbons, lofts, boxes on top of :class:`weldpath.scenes.geometry.MeshBuilder`),
:mod:`~tools.scenegen.checks` (exact clearance measurements, also used by the tests) and
:mod:`~tools.scenegen.generate` (files and command line). The joints themselves,
:mod:`weldpath.scenes.table1`, stay in the package as reference data.
"""
