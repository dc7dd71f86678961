"""The leaderboard's analyses: each module computes one part of a
:class:`~c2bench.leaderboard.model.Table` (or of the
:class:`~c2bench.leaderboard.model.Report`) from the runs of a table, numbers only.

================================  ================================================================
module                            fills
================================  ================================================================
:mod:`.returns`                   ``methods``, ``columns``, ``comparisons``, ``settings``,
                                  ``initial_matches``
:mod:`.paper`                     ``ordering_checks``, ``paper_pairs``, ``paper_means``
:mod:`.budget`                    ``budget_matched``
:mod:`.beta`                      ``betas``
:mod:`.probe`                     ``probes``, ``probe_comparisons`` (and reads ``probe.jsonl``)
:mod:`.ablations`                 ``ablation``
:mod:`.retrain`                   ``retrain``
:mod:`.return_terms`              ``return_terms``
:mod:`.normalised`                :attr:`Report.normalised` (across tables)
:mod:`.cross_ground`              :attr:`Report.cross_ground` (across tables: each robot's
                                  designs retrained on each ground)
:mod:`.common`                    what several share: control arms' names, the pair check
================================  ================================================================

:func:`~c2bench.leaderboard.aggregate.build_table` calls each one;
:func:`~c2bench.leaderboard.aggregate.build_report` groups the runs into tables. The words
are :mod:`~c2bench.leaderboard.views`'s. Every public name is also importable from
:mod:`~c2bench.leaderboard.aggregate`, where they were defined before.
"""
