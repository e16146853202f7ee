/* QEMU mps2-an386 (Cortex-M4F): code in ZBT SSRAM1 at 0x0000_0000 (4 MiB, where QEMU loads the
   image), data in SSRAM2/3 at 0x2000_0000. RAM is declared as 64 KiB, the size of a typical
   small Cortex-M4F part, so the stack painting at reset covers a realistic region. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
