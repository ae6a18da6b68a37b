"""The size-aware threshold rule (``threshold-size``): one threshold per platoon position, r(k).

Everything is the paper's threshold rule (:class:`~platoonopt.controllers.threshold.ThresholdController`:
the chain, the catch-up, the chase and the closing after the junction), except the admission test: a
CAV whose headway to the previous CAV is h joins as the k-th trailing member of that CAV's platoon
when h < r(k). The table r(1), r(2), ... comes from the constructor, else from each junction's
``JunctionInfo.threshold_s_by_size`` (``RunParams.threshold_s_by_size``, ``threshold_s_by_size=auto``
for the closed-loop optimum of :mod:`platoonopt.analysis.size_thresholds`); positions past the table
use its last entry, and a junction without a table uses its single threshold at every position.
"""

from __future__ import annotations

from collections.abc import Sequence

from platoonopt.controllers.base import register_controller
from platoonopt.controllers.threshold import ThresholdController
from platoonopt.params import size_table


class ThresholdSizeController(ThresholdController):
    """Coordinate a follower when its headway is below the threshold of the position it would take.

    Args:
        threshold_s_by_size: r(1), r(2), ... (s) at every junction (a list, or a string such as
            ``"30,20,10"``); ``None`` uses each junction's ``JunctionInfo.threshold_s_by_size``.
        threshold_s: the single threshold used where no table is given (as for ``threshold``).
        **options: the other options of :class:`~platoonopt.controllers.threshold.ThresholdController`.
    """

    name = "threshold-size"

    def __init__(
        self,
        threshold_s_by_size: Sequence[float] | str | None = None,
        threshold_s: float | None = None,
        **options: object,
    ) -> None:
        super().__init__(threshold_s=threshold_s, **options)  # type: ignore[arg-type]
        self.threshold_s_by_size = (
            None if threshold_s_by_size is None else size_table("threshold_s_by_size", threshold_s_by_size)
        )

    def table_for(self, junction_id: str) -> tuple[float, ...]:
        """r(1), r(2), ... (s) in force at ``junction_id`` (empty: the single threshold everywhere)."""
        if self.threshold_s_by_size is not None:
            return self.threshold_s_by_size
        return self._ctx().junction(junction_id).threshold_s_by_size

    def threshold_at(self, junction_id: str, position: int) -> float:
        table = self.table_for(junction_id)
        if not table:
            return self.threshold_for(junction_id)
        return table[min(position, len(table)) - 1]


register_controller(ThresholdSizeController.name, ThresholdSizeController)
