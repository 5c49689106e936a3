"""Headless, seeded reproductions of the thesis's experiments (issue 6), ROS-free.

* :mod:`.base` -- the :class:`Experiment` interface, :class:`Protocol`, :class:`Analysis`.
* :mod:`.runner` -- :func:`run` (trials over worker processes, files under ``out/<name>/``)
  and :func:`run_many` (several experiments and ``REPORT.md``).
* :mod:`.registry` -- name -> experiment class; adding one is one line.
* :mod:`.stats` -- mean, std, 95 % confidence interval, Welch / Mann-Whitney tests.
* :mod:`.progress` -- the progress bar.
* :mod:`.learning` -- the learning experiment (Figure 8-10, Tables 8.3 and 8.4, sections 8.5.2-8.5.3).

Adding an experiment::

    class MyExperiment(Experiment):
        name = "myexp"; title = "..."; claim = "the thesis found ..."
        protocol = Protocol(trials=20, robots=5, duration=600.0, options={"start": "random"})
        def cells(self, protocol): return [{"variant": "a"}, {"variant": "b"}]
        def trial(self, config, seed): ...  # -> {"metric": 1.0, ...} from ground truth
        def analyse(self, rows, protocol, out_dir): ...  # -> Analysis(...)

and one line ``"myexp": "nerd_herd_ros.experiments.myexp:MyExperiment"`` in
:data:`.registry.EXPERIMENTS`.
"""

from .base import DIFFERS, FIGDIR, PARTLY, REPRODUCED, Analysis, Experiment, Protocol
from .runner import RunResult, run, run_many, trial_seed

__all__ = [
    "DIFFERS",
    "FIGDIR",
    "PARTLY",
    "REPRODUCED",
    "Analysis",
    "Experiment",
    "Protocol",
    "RunResult",
    "run",
    "run_many",
    "trial_seed",
]
