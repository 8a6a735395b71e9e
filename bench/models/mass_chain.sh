#!/usr/bin/env bash
# Writes the spec of a chain of N levitated masses to stdout: magnet k hangs
# from mass k-1 (mass 0 is the frame) and pulls mass k up with
# F_k = km i_k^2 / gap_k^2; neighbouring masses are joined by springs; every
# coil is voltage driven with L_k = 2 km / gap_k, so
#   L_k di_k/dt = u_k - R i_k - i_k dL_k/dt.
# 3N states, outputs z_1..z_N, relative degree 3 each. The family measures how
# the generator's cost grows with the model (docs/performance.md).
# Usage: bash bench/models/mass_chain.sh N > chain.toml
set -euo pipefail
n=${1:?usage: mass_chain.sh N}
cat <<HEAD
name  = "mass_chain_$n"
title = "$n spring-coupled levitated masses, voltage-driven coils"

[parameters]
m    = { value = 0.5, unit = "kg" }
km   = { value = 2.5e-5, unit = "N m^2/A^2", doc = "F = km i^2 / gap^2" }
ks   = { value = 400, unit = "N/m", doc = "spring between neighbouring masses" }
R    = { value = 2, unit = "Ohm" }
g0   = { value = 0.005, unit = "m", doc = "nominal gap" }
grav = { value = 9.81, unit = "m/s^2" }

[definitions]
HEAD
for k in $(seq 1 "$n"); do
  if [ "$k" -eq 1 ]; then above="0"; vabove="0"; else above="z$((k-1))"; vabove="v$((k-1))"; fi
  echo "gap$k = \"g0 + z$k - $above\""
  echo "F$k = \"km*i$k^2/gap$k^2\""
  echo "gaprate$k = \"v$k - $vabove\""
done
for k in $(seq 1 "$n"); do
  if [ "$k" -eq 1 ]; then spring_up="-ks*z1"; else spring_up="-ks*(z$k - z$((k-1)))"; fi
  if [ "$k" -lt "$n" ]; then below=" + F$((k+1))/m + ks*(z$((k+1)) - z$k)/m"; else below=""; fi
  cat <<STATE

[[state]]
name = "z$k"
rate = "v$k"
unit = "m"

[[state]]
name = "v$k"
rate = "grav - F$k/m + ($spring_up)/m$below"
unit = "m/s"

[[state]]
name = "i$k"
rate = "gap$k*(u$k - R*i$k)/(2*km) + i$k*gaprate$k/gap$k"
unit = "A"
STATE
done
for k in $(seq 1 "$n"); do printf '\n[[input]]\nname = "u%d"\nunit = "V"\n' "$k"; done
for k in $(seq 1 "$n"); do printf '\n[[output]]\nname = "y%d"\nexpr = "z%d"\n' "$k" "$k"; done
poles=""
for k in $(seq 1 "$n"); do poles+="${poles:+, }[-20, -30, -40]"; done
cat <<TAIL

[[controller]]
name   = "fl"
method = "io_linearization"
poles  = [$poles]
TAIL
