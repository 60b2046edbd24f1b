#!/bin/sh
cd "$(dirname "$0")" && exec liggghts -in in.moduli -log log.liggghts >log.txt 2>&1
