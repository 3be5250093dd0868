/* ARM semihosting (BKPT 0xAB): console output and input, and exit. */
#include "firmware/targets/semihost.h"

static int hl_semihost_call(int op, const void* arg) {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void hl_semihost_write(const char* text) { (void)hl_semihost_call(0x04, text); /* SYS_WRITE0 */ }

void hl_semihost_exit(int status) {
  /* SYS_EXIT with ADP_Stopped_ApplicationExit; QEMU exits with 0 for it. A
   * failure is reported in the text before (the comparator reads it). */
  (void)status;
  (void)hl_semihost_call(0x18, (const void*)0x20026);
}

int hl_semihost_open(const char* name, int mode) {
  unsigned length = 0;
  while (name[length]) ++length;
  const unsigned args[3] = {(unsigned)(unsigned long)name, (unsigned)mode, length};
  return hl_semihost_call(0x01, args);
}

int hl_semihost_read(int handle, void* buffer, int capacity) {
  /* SYS_READ returns the number of bytes *not* read. */
  const unsigned args[3] = {(unsigned)handle, (unsigned)(unsigned long)buffer, (unsigned)capacity};
  const int left = hl_semihost_call(0x06, args);
  if (left < 0 || left > capacity) return 0;
  return capacity - left;
}

int hl_semihost_write_handle(int handle, const void* data, int size) {
  const unsigned args[3] = {(unsigned)handle, (unsigned)(unsigned long)data, (unsigned)size};
  return hl_semihost_call(0x05, args);
}
