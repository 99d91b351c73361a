# clang-tidy checks for the target code (tests/sh/lint.sh). Off, and why:
#  bugprone-easily-swappable-parameters: flags every (s, c, in, out) step signature; the types
#    already differ where it matters.
#  cert-*/insecureAPI buffer checks: memcpy/memset of fixed-size structs are the idiom here.
#  misc-no-recursion stays on (no recursion is a team rule).
Checks: >
  -*,
  bugprone-*,
  -bugprone-easily-swappable-parameters,
  cert-*,
  clang-analyzer-*,
  -clang-analyzer-security.insecureAPI.DeprecatedOrUnsafeBufferHandling,
  misc-*,
  performance-*,
  portability-*,
  readability-braces-around-statements,
  readability-misleading-indentation,
  readability-non-const-parameter,
  readability-redundant-declaration,
  readability-inconsistent-declaration-parameter-name,
  readability-duplicate-include
WarningsAsErrors: ''
HeaderFilterRegex: '^(firmware|hal)/'
