# clang-tidy checks for the target code (tests/sh/lint.sh). Off, and why:
#  bugprone-easily-swappable-parameters: flags every (s, c, in, out) step signature; the types
#    already differ where it matters.
#  cert-*/insecureAPI buffer checks: memcpy/memset of fixed-size structs are the idiom here.
#  misc-no-recursion stays on (no recursion is a team rule).
#  For board/ (tests/sh/lint.sh): performance-no-int-to-ptr is off, its registers are addresses
#    (docs/misra-deviations.md, Rule 11.4); the linker script's symbols (__stack_top, ...) carry
#    a NOLINT of bugprone-reserved-identifier where they are declared.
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
HeaderFilterRegex: '^(firmware|hal|board)/'
