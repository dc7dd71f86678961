"""The report's views: the words of a :class:`~c2bench.leaderboard.model.Report`.

* :mod:`.words`: the notes and every sentence (shared by the Markdown and JSON views)
* :mod:`.markdown`: ``LEADERBOARD.md``
* :mod:`.results_json`: the dict written as ``results.json``
* :mod:`.results_csv`: ``results.csv``, rows read from that same dict

:mod:`~c2bench.leaderboard.render` re-exports each public name from where it was before.
"""
