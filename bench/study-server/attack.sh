#!/usr/bin/env bash
# The study server under attack, larger than the tests make it (crates/tmqa-cli/tests/study):
# the load test of 200 participants beside 0 (the baseline), 2,000 and 3,500 half-open
# connections, and the flood test with more refused requests. Prints each run's summary
# line (rating latency p50/p99, shutdown time; flood rate, database and log growth).
# Usage: bash bench/study-server/attack.sh [FLOOD_REQUESTS]   (default 300000)
set -euo pipefail
cd "$(dirname "$0")/../.."
flood=${1:-300000}
cargo test --release -p tmqa-cli --test study --no-run >/dev/null 2>&1
run() { cargo test --release -p tmqa-cli --test study -- --exact "$1" --nocapture 2>&1 | grep -E "^(load test|slow clients|flood test)|panicked|FAILED" || true; }
for slow in 0 2000 3500; do
  echo "== $slow half-open connections"
  TMQA_SLOW_CLIENTS=$slow run two_hundred_participants_complete_beside_two_thousand_half_open_connections
done
echo "== flood of $flood requests"
TMQA_FLOOD_REQUESTS=$flood run attack::a_flood_of_refused_requests_leaves_the_log_bounded_and_the_real_refusals_on_the_admin_page
