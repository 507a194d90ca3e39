"""Meshcat visualisation of scenes, trees and planned motions (reserved for the viz issue).

Planners expose trees and paths as plain arrays; only this package will import meshcat.
"""
