/* Configure-time check (CMakeLists.txt): exits 0 if this CPU runs code built
 * for HEXAPOD_ISA_NAME. Built without -march, so it runs anywhere. */
int main(void) {
  __builtin_cpu_init();
  return __builtin_cpu_supports(HEXAPOD_ISA_NAME) ? 0 : 1;
}
