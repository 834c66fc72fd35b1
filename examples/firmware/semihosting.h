/*
 * The two Arm semihosting calls the firmware example needs: text to the host's console and
 * program exit (which makes QEMU terminate with status 0 on success, 1 on failure).
 * Part of pdcodegen's firmware example (not generated).
 */
#ifndef SEMIHOSTING_H
#define SEMIHOSTING_H

void semihosting_write(const char *text);
void semihosting_exit(int success) __attribute__((noreturn));

#endif /* SEMIHOSTING_H */
