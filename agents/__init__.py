"""Agents of phydrl-bench and the plug-in API (:mod:`agents.api`, :mod:`agents.registry`)."""
