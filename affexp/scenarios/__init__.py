"""Scenario files shipped with affexp (``execute.scenarios=<file name without .yaml>``).

``sample_plans.yaml`` holds the thesis' sample plans of figures 7.2 and 7.3: three scenes
for each of the four goals. See :mod:`affexp.execution.scenarios` for the format.
"""
