"""Tune: studies and campaigns over the executors of ``walktune.execution``.

``run_study`` (``tuning.run``) drives one study file, ``run_campaign`` (``tuning.campaign``) a grid of
them; ``walktune.tune`` / ``walktune.campaign`` (``tuning.api``) are the public entry points. Settings
live in ``tuning.settings`` (a study) and ``tuning.campaign_settings`` (a campaign); ``tuning.studies``
picks the study kind (``Study``, or ``FidelityStudy`` for multi-fidelity rungs).
"""
