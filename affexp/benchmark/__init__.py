"""The scene benchmark: does a learned model's plan reach its goal in scenes nobody tuned for?

* :mod:`.families` - how scenes are drawn per goal: positives from a witness plan, negatives
  without what the goal needs;
* :mod:`.verify` - running a witness in the simulator (ground truth and the goal's terms);
* :mod:`.generate` - the seeded, cached scene set behind ``execute.scenarios=benchmark``;
* :mod:`.summary` - per-goal metrics of one job's results; :mod:`.report` - tables over
  methods and pipeline seeds (``python -m affexp.benchmark.report <sweep dir>``).
"""
