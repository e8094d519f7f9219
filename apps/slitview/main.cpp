#include <cstdio>
int main() { std::puts("slitview"); return 0; }
