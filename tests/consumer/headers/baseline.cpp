// The standard library as this compiler provides it: what an installed odestudy header may
// include besides odestudy's own headers and its public dependencies'.
#if __has_include(<bits/stdc++.h>)
#include <bits/stdc++.h>  // libstdc++: every standard header
#endif
#ifdef _OPENMP
#include <omp.h>  // OpenMP, a public dependency: its header is the compiler's
#endif
