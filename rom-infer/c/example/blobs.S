/* The model file and the forcing sequence, embedded from the files check.sh writes
   (ROM_MODEL_PATH, ROM_FORCING_PATH: string macros on the command line). Both start 4-byte
   aligned: rom_model_init uses the model's f32 arrays in place. */
    .section .rodata.rom_model, "a"
    .balign 4
    .global rom_model_file
rom_model_file:
    .incbin ROM_MODEL_PATH
    .global rom_model_file_end
rom_model_file_end:

    .section .rodata.rom_forcing, "a"
    .balign 4
    .global rom_forcing
rom_forcing:
    .incbin ROM_FORCING_PATH
    .global rom_forcing_end
rom_forcing_end:
