"""The command-line tools, one module each (``main()``), and what they share (``common``).

``python -m uav_dmpc.NAME`` runs the module uav_dmpc/NAME.py, which only calls ``cli.NAME.main``:
the tools' code lives here, their names stay where users type them (uav_dmpc/tools.py lists them).
"""
