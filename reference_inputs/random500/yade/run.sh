#!/bin/sh
cd "$(dirname "$0")" && exec yade -j1 -n -x moduli.py >log.txt 2>&1
