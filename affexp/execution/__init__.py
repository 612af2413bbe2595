"""Executing plans in the simulator, monitoring them and judging them by ground truth.

* :mod:`~affexp.execution.scenarios` - scenario files and generators (robustness grid),
* :mod:`~affexp.execution.executor` - runs a plan, perceives after each action, replans,
* :mod:`~affexp.execution.monitor` - the thesis' affordance-based execution monitoring,
* :mod:`~affexp.execution.replanning` - planning again mid-execution (effect goals keep progress),
* :mod:`~affexp.execution.outcomes` - ground-truth success criteria per goal,
* :mod:`~affexp.execution.results` - the public ``results.jsonl`` format,
* :mod:`~affexp.execution.report` - tables, summary metrics and figures,
* :mod:`~affexp.execution.recording` - executions in the rerun recording.

The stage that ties them together is :func:`affexp.stages.evaluate.evaluate`.
"""
