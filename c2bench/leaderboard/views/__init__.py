"""The report's views: the words of a :class:`~c2bench.leaderboard.model.Report`.

* :mod:`.words`: the notes and every sentence (the Markdown view's)
* :mod:`.markdown`: ``LEADERBOARD.md``, worded from the model
* :mod:`.results_json`: the dict written as ``results.json``, ``dataclasses.asdict`` of the model
* :mod:`.results_csv`: ``results.csv``, rows read from that same dict

:mod:`~c2bench.leaderboard.render` re-exports each public name from where it was before.
"""
