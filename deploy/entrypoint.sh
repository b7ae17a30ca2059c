#!/usr/bin/env bash
# Container entrypoint: the first argument picks the program.
#   learner ARGS... | dehp-learner ARGS...   the learner
#   actor ARGS...   | dehp-actor ARGS...     an actor
#   dehp ARGS...    | status ARGS...         the CLI (`status` = `dehp status`)
# Anything else runs as given (a shell for debugging, say).
set -euo pipefail
if (($# == 0)); then set -- learner --help; fi
cmd=$1
shift
case "$cmd" in
  learner | dehp-learner) exec dehp-learner "$@" ;;
  actor | dehp-actor) exec dehp-actor "$@" ;;
  status) exec dehp status "$@" ;;
  dehp) exec dehp "$@" ;;
  *) exec "$cmd" "$@" ;;
esac
