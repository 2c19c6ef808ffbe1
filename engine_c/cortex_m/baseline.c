/* The baseline of the footprint programs: startup and semihosting, nothing else. */
int main(void) { return 0; }
