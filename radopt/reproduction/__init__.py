"""Reproduction of the source paper's Table 1 and figures (Nallapu et al. 2017)."""

from radopt.reproduction.table1 import Table1Reproduction, Table1Row, reproduce_table1

__all__ = ["Table1Reproduction", "Table1Row", "reproduce_table1"]
