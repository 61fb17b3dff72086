"""``managed_descent_estimator``: ``descent_estimator`` as a managed (lifecycle) node.

Run: ``managed_descent_estimator --ros-args --params-file ...`` (the parameters of
``descent_estimator``), then drive it with the standard lifecycle services
(``lifecycle_msgs/srv/ChangeState`` on ``~/change_state``, ``ros2 lifecycle set /descent_estimator
activate``). rclpy's ``LifecycleNodeMixin`` is added to :class:`DescentEstimatorNode`:

* the node is built as ``descent_estimator`` builds itself (parameters declared and checked, the
  system loaded, subscriptions, publishers, diagnostics): a bad parameter still ends it at start;
* unconfigured and inactive: every sample is counted (``node_rejected.<input>.disabled``) and
  dropped, nothing is published but ``/diagnostics``; ``~/enable`` is refused;
* ``activate``: samples are processed (the filter initialises from the next ones);
  ``deactivate``: back to dropping, held samples discarded; ``cleanup``: the filter is reset
  (reason ``lifecycle_cleanup``); ``shutdown``: dropping, as before the spin ends.

``configure`` does no work of its own (the parameters are read at construction, as the
read-only ones must be): it only records the transition.
"""

from __future__ import annotations

import sys
from typing import Any

from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from std_srvs.srv import SetBool

from parachute_ros.ros.descent_estimator import DescentEstimatorNode
from parachute_ros.ros.runtime import log, run_node
from parachute_ros.ros.share import use_installed_config


class ManagedDescentEstimatorNode(LifecycleNodeMixin, DescentEstimatorNode):
    def __init__(self, **kwargs: Any) -> None:
        DescentEstimatorNode.__init__(self, **kwargs)
        LifecycleNodeMixin.__init__(self, enable_communication_interface=True)
        self.active = False
        self.enabled = False  # unconfigured: samples are dropped until activate

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        log(self).info("configured (parameters were read at start)")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = self.enabled = True
        log(self).info("active: processing samples")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = self.enabled = False
        self.merger.clear()
        log(self).info("inactive: samples are counted and dropped")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._restart_filter("lifecycle_cleanup", "lifecycle cleanup")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = self.enabled = False
        return TransitionCallbackReturn.SUCCESS

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if not self.active:
            response.success = False
            response.message = "not active: use the lifecycle transitions (activate) instead of ~/enable"
            return response
        return super()._on_enable(request, response)


def main(args: list[str] | None = None) -> int:
    use_installed_config()
    return run_node(ManagedDescentEstimatorNode, "managed_descent_estimator", args)


if __name__ == "__main__":
    sys.exit(main())
