/* Semihosting console of the self-test, benchmark and processor-in-the-loop images. */
#ifndef HOVERLAB_FIRMWARE_TARGETS_SEMIHOST_H_
#define HOVERLAB_FIRMWARE_TARGETS_SEMIHOST_H_
#ifdef __cplusplus
extern "C" {
#endif
void hl_semihost_write(const char* text);
void hl_semihost_exit(int status);
/* SYS_OPEN of a host file (mode as the semihosting spec numbers them: 1 "rb", 5 "wb"):
 * its handle, or -1. */
int hl_semihost_open(const char* name, int mode);
/* SYS_READ: reads at most `capacity` bytes: the count read (a pipe may give fewer), 0 at the
 * end of the file. */
int hl_semihost_read(int handle, void* buffer, int capacity);
/* SYS_WRITE of `size` bytes; 0 when all were written. */
int hl_semihost_write_handle(int handle, const void* data, int size);
#ifdef __cplusplus
}
#endif
#endif
