"""flutter_ros: a nonlinear aeroelastic missile-fin model (slender wing/body, hinge freeplay) and its ROS 2 node.

The core imports numpy/scipy (numba for the compiled kernels) and no ROS, floor on floor: ``model``
(configuration, geometry, aerodynamics, the freeplay regions' systems) → ``integrate`` (the steppers on one base,
``Stepper`` and ``BatchStepper``: the exact piecewise-linear stepper, the paper's Hénon RK4 and the compiled
batch, chosen by name, with the tangent flow for monodromy matrices and Lyapunov exponents) → ``analysis`` (the
trajectory record and its analyses) and ``studies`` (flutter, simulation, sweeps, maps, figures) → ``fin`` (the
fin in SI units for a live run) → ``interface`` (the fin's ROS interface as data: its topics declared once, the
node's typed settings) → ``runs`` (a recorded run: read, decoded, reported). ``bag`` is the MCAP recorder and
reader beside it, ``ros`` the thin ROS 2 layer, ``controllers`` example controllers, ``testing`` the pytest kit,
``commands`` and ``cli`` the ``flutter-ros`` command line (``tests/test_layers.py`` holds the floors).
"""

__version__ = "0.1.0"
