"""Dual-arm planning: prioritised (the slave avoids the moving main arm) and composite 12-DOF.

Reserved for the dual-arm issue; single-group joint-space planning is in ``bpfps.jointspace``.
"""
