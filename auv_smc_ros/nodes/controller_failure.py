"""
What a failed goal does, as the controller node hears it from the supervisor.

A failed goal is an empty plan (a zero wrench: ``surface``'s no thrust and no yaw moment too);
the latched ``failure_action`` (std_msgs/String: '', ``hold`` or ``surface``,
:mod:`~auv_smc_ros.core.guidance.failure`) says which, reported on /diagnostics. An unknown
action is refused in one line naming it; the last one is kept.
"""

from typing import Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.failure import FailureAction, surfacing
from std_msgs.msg import String


class FailureActionMixin:
    """The controller node's ``failure_action`` subscriber and its ``surfacing`` flag."""

    failure_action: Optional[FailureAction] = None

    def on_failure_action(self, msg: String) -> None:
        """Take what a failed goal does ('': none has failed); refuse an unknown action."""
        try:
            self.failure_action = FailureAction.parse(msg.data, 'failure_action.data') \
                if msg.data else None
        except ConfigError as err:
            self._log.error('failure_action', f'{err}; the last one kept')

    @property
    def surfacing(self) -> bool:
        """Tell whether the vehicle surfaces: the plan is empty after a failed goal's surface."""
        return surfacing(self.failure_action, self.failure_action is not None) and \
            not len(self.plan)


__all__ = ['FailureActionMixin']
