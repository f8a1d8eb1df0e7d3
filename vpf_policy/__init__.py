"""vpf_policy: the yaw regressor as a LeRobot policy (type `vpf`), backbones, feature caching,
training, closed-loop evaluation, Rerun logging and the gymnasium environment.

    vpf-run                                  # record -> train -> eval for path1 (the default)

Importing this package registers the `vpf` policy type with LeRobot (so
`lerobot-train --policy.discover_packages_path=vpf_policy --policy.type=vpf` finds it).
"""

from vpf_policy.configuration_vpf import VPFConfig  # noqa: F401  (registers policy type "vpf")
