"""The fin's ROS interface as data, no ROS: its topics declared once (:mod:`.topics`) and the sim node's typed
settings (:mod:`.settings`), from which the node, the run reader, the layouts and the parameters are derived;
:mod:`.tables` writes docs/node.md's topic table and msg_config/sim.yaml's ``topics:`` section from them."""
