#!/usr/bin/env bash
# Writes the spec of the 16-state 4-DOF rotor of specs/amb_voltage4.toml
# (eight voltage-driven coils) with an exact input-output linearization
# instead of its backstepping laws: outputs x_G, y_G, theta_y, theta_x and
# one coil current of each opposed pair (relative degrees 3,3,3,3,1,1,1,1).
# Usage: bash bench/models/rotor16.sh > rotor16.toml
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
sed -e '/^\[\[controller\]\]/,$d' -e 's/^name   = "amb_voltage4"/name   = "rotor16"/' "$root/specs/amb_voltage4.toml"
for coil in xi1 xi2 xi5 xi6; do printf '\n[[output]]\nname = "%s_m"\nexpr = "%s"\n' "$coil" "$coil"; done
cat <<'TAIL'

[[controller]]
name    = "io"
method  = "io_linearization"
outputs = ["x_G_m", "y_G_m", "theta_y_m", "theta_x_m", "xi1_m", "xi2_m", "xi5_m", "xi6_m"]
poles   = [[-100, -120, -140], [-100, -120, -140], [-100, -120, -140], [-100, -120, -140], [-300], [-300], [-300], [-300]]
TAIL
