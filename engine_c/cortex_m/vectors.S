/* The golden vectors, generated at build time by tests/cortex_m/make_vectors.py
 * into the build's vector directory (found through the assembler's -I). */
    .section .testdata, "a"
    .macro blob name, file
    .balign 4
    .global \name, \name\()_end
\name:
    .incbin "\file"
\name\()_end:
    .endm

    blob vec_team0, "team0.bin"
    blob vec_team1, "team1.bin"
    blob vec_team2, "team2.bin"
    blob vec_team3, "team3.bin"
    blob vec_frames, "frames.bin"
    blob vec_mutations, "mutations.bin"
    blob vec_radio, "radio.bin"
