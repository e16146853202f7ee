/* QEMU mps2-an386 (Cortex-M4F), the same map as the Rust firmware's memory.x: code and read-only
   data in ZBT SSRAM1 at 0x0000_0000 (4 MiB, where QEMU loads the image and reads the vector
   table), data in SSRAM2/3 at 0x2000_0000, declared as 64 KiB like a small Cortex-M4F part.
   The stack grows down from the top of RAM to the end of .bss. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}

ENTRY(reset_handler)

SECTIONS
{
  .vector_table ORIGIN(FLASH) :
  {
    KEEP(*(.vector_table))
  } > FLASH

  .text :
  {
    *(.text .text.*)
  } > FLASH

  .rodata : ALIGN(4)
  {
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx :
  {
    *(.ARM.exidx .ARM.exidx.* .gnu.linkonce.armexidx.*)
  } > FLASH

  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  _stack_bottom = _ebss;
  _stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
