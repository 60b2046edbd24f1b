#!/bin/sh
cd "$(dirname "$0")" && exec lmp -in in.moduli >log.txt 2>&1
