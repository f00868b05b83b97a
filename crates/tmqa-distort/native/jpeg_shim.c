/* JPEG through libjpeg(-turbo), as Pillow uses it. Encoding: an RGB buffer, configured as Pillow's
 * JpegEncode.c configures it for save(quality=Q) with default options: jpeg_set_defaults
 * (YCbCr, 2x2 luma sampling = 4:2:0, standard Huffman tables, islow DCT), then
 * jpeg_set_quality(Q, force_baseline=TRUE), JFIF header, no optimisation, not progressive. */
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jpeglib.h>

struct shim_error {
    struct jpeg_error_mgr mgr;
    jmp_buf jump;
    char *message;
    size_t message_len;
};

static void shim_error_exit(j_common_ptr cinfo) {
    struct shim_error *err = (struct shim_error *)cinfo->err;
    char buffer[JMSG_LENGTH_MAX];
    (*cinfo->err->format_message)(cinfo, buffer);
    if (err->message_len > 0) {
        strncpy(err->message, buffer, err->message_len - 1);
        err->message[err->message_len - 1] = '\0';
    }
    longjmp(err->jump, 1);
}

int tmqa_jpeg_encode_rgb(const unsigned char *rgb, unsigned width, unsigned height, int quality,
                         unsigned char **out, unsigned long *out_len, char *message,
                         size_t message_len) {
    struct jpeg_compress_struct cinfo;
    struct shim_error err;
    /* volatile: read after longjmp */
    unsigned char *volatile buffer = NULL;
    unsigned long size = 0;
    cinfo.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = shim_error_exit;
    err.message = message;
    err.message_len = message_len;
    if (setjmp(err.jump)) {
        jpeg_destroy_compress(&cinfo);
        free(buffer);
        return 1;
    }
    jpeg_create_compress(&cinfo);
    jpeg_mem_dest(&cinfo, (unsigned char **)&buffer, &size);
    cinfo.image_width = width;
    cinfo.image_height = height;
    cinfo.input_components = 3;
    cinfo.in_color_space = JCS_RGB;
    jpeg_set_defaults(&cinfo);
    jpeg_set_quality(&cinfo, quality, TRUE);
    jpeg_start_compress(&cinfo, TRUE);
    while (cinfo.next_scanline < cinfo.image_height) {
        JSAMPROW row = (JSAMPROW)(rgb + (size_t)cinfo.next_scanline * width * 3);
        jpeg_write_scanlines(&cinfo, &row, 1);
    }
    jpeg_finish_compress(&cinfo);
    jpeg_destroy_compress(&cinfo);
    *out = buffer;
    *out_len = size;
    return 0;
}

void tmqa_jpeg_free(unsigned char *buffer) { free(buffer); }

/* Decodes a JPEG to RGB with libjpeg's defaults (islow IDCT, fancy upsampling), as Pillow's
 * Image.open(...).convert("RGB") does, so that resampled textures start from the same pixels.
 * On success returns 0 and a malloc'd buffer of width * height * 3 bytes. */
int tmqa_jpeg_decode_rgb(const unsigned char *data, unsigned long len, unsigned char **out,
                         unsigned *width, unsigned *height, char *message, size_t message_len) {
    struct jpeg_decompress_struct cinfo;
    struct shim_error err;
    unsigned char *volatile pixels = NULL;
    cinfo.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = shim_error_exit;
    err.message = message;
    err.message_len = message_len;
    if (setjmp(err.jump)) {
        jpeg_destroy_decompress(&cinfo);
        free(pixels);
        return 1;
    }
    jpeg_create_decompress(&cinfo);
    jpeg_mem_src(&cinfo, data, len);
    jpeg_read_header(&cinfo, TRUE);
    cinfo.out_color_space = JCS_RGB;
    jpeg_start_decompress(&cinfo);
    size_t stride = (size_t)cinfo.output_width * 3;
    pixels = malloc(stride * cinfo.output_height + 1);
    while (cinfo.output_scanline < cinfo.output_height) {
        JSAMPROW row = (JSAMPROW)(pixels + stride * cinfo.output_scanline);
        jpeg_read_scanlines(&cinfo, &row, 1);
    }
    *width = cinfo.output_width;
    *height = cinfo.output_height;
    jpeg_finish_decompress(&cinfo);
    jpeg_destroy_decompress(&cinfo);
    *out = pixels;
    return 0;
}
