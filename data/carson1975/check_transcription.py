#!/usr/bin/env python3
"""Checks the CSV transcriptions of Carson (1975), Tables 1-6, against the thesis text.

Usage: check_transcription.py THESIS.txt  (e.g. ../shared/seed/carson1975_strategy_model_of_the_driver.txt)
Prints one line per table and exits non-zero on any difference. Standard library only.
"""
import csv
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
TABLES = [("TABLE 1", "carson1975_table1_subjects"), ("TABLE 2", "carson1975_table2_gains"),
          ("TABLE 3", "carson1975_table3_phase1_models"),
          ("TABLE 4", "carson1975_table4_phase2_parameters"),
          ("TABLE 5", "carson1975_table5_phase2_models")]


def text_rows(lines, title):
    start = next(k for k, l in enumerate(lines) if l.strip() == title)
    rows = []
    for l in lines[start + 1:]:
        f = [x for x in re.split(r"[\t ]+", l.strip()) if x]
        if len(f) > 2 and re.fullmatch(r"\d+", f[0]):
            rows.append([float(x) for x in f[1:]])
            if len(rows) == 10:
                break
    return start + 1, rows


def csv_rows(stem):
    with open(os.path.join(HERE, stem + ".csv")) as f:
        rows = list(csv.reader(l for l in f if not l.startswith("#")))
    return [[float(x) for x in r[1:]] for r in rows[1:]]


def main():
    lines = open(sys.argv[1], encoding="utf-8").read().splitlines()
    bad = 0
    for title, stem in TABLES:
        line, t = text_rows(lines, title)
        c = csv_rows(stem)
        diff = [(i + 1, a, b) for i, (a, b) in enumerate(zip(t, c)) if a != b]
        bad += len(diff) + (len(t) != 10) + (len(c) != 10)
        print(f"{title} (text line {line}) vs {stem}.csv: {len(t)} rows, differences {diff}")
    k = next(k for k, l in enumerate(lines) if l.strip() == "TABLE 6")
    b = next(l for l in lines[k:] if l.startswith("b\t")).replace("*", "").split("\t")[1:]
    r = next(l for l in lines[k:] if l.startswith("r\t")).split("\t")[1:]
    with open(os.path.join(HERE, "carson1975_table6_regression.csv")) as f:
        rows = list(csv.reader(l for l in f if not l.startswith("#")))[1:]
    t6 = [[float(b[i]), float(r[i])] for i in range(3)]
    c6 = [[float(x) for x in row[1:]] for row in rows]
    bad += t6 != c6
    print(f"TABLE 6 (text line {k + 1}) vs carson1975_table6_regression.csv: "
          f"{'same' if t6 == c6 else 'DIFFERENT'} {t6}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
