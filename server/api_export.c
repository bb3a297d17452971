/* api_export.c — whole-run downloads: samples.csv and export.json, streamed.
 *
 * A one-hour run is hundreds of megabytes of CSV, so nothing is built in memory: a
 * short-lived thread writes the store's export into a pipe and MHD sends what comes
 * out of the other end. If the browser goes away the writer gets EPIPE (SIGPIPE is
 * ignored by the daemon), the store call fails, and the thread ends. */
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "api.h"
#include "api_backend.h"

typedef struct export_job {
    int64_t id;
    int fd;
    bool json;
} export_job_t;

static void *export_main(void *arg)
{
    export_job_t *job = arg;
    FILE *f = fdopen(job->fd, "w");
    if (f) {
        char err[256];
        if (job->json)
            store_samples_write_json(bk_store(), job->id, f, err, sizeof err);
        else
            store_samples_write_csv(bk_store(), job->id, f, err, sizeof err);
        fclose(f);
    } else {
        close(job->fd);
    }
    free(job);
    return NULL;
}

enum MHD_Result api_export_serve(const http_req_t *req, int64_t id, const char *format)
{
    store_status_t st;
    char err[256];
    int rc = store_experiment_get_status(bk_store(), id, &st, err, sizeof err);
    if (rc == STORE_NOT_FOUND)
        return http_send_error(req->conn, 404, "no experiment %lld", (long long)id);
    if (rc < 0)
        return http_send_error(req->conn, 500, "%s", err);
    int fds[2];
    if (pipe2(fds, O_CLOEXEC))
        return http_send_error(req->conn, 503, "cannot start the export now");
    export_job_t *job = malloc(sizeof *job);
    pthread_t th;
    bool json = format[0] == 'j';
    if (job) {
        *job = (export_job_t){.id = id, .fd = fds[1], .json = json};
        if (pthread_create(&th, NULL, export_main, job)) {
            free(job);
            job = NULL;
        }
    }
    if (!job) {
        close(fds[0]);
        close(fds[1]);
        return http_send_error(req->conn, 503, "cannot start the export now");
    }
    pthread_detach(th);
    struct MHD_Response *r = MHD_create_response_from_pipe(fds[0]);
    if (!r) {
        close(fds[0]);
        return MHD_NO;
    }
    char disp[96];
    snprintf(disp, sizeof disp, "attachment; filename=\"hilbench-%lld.%s\"", (long long)id,
             json ? "json" : "csv");
    MHD_add_response_header(r, "Content-Type",
                            json ? "application/json" : "text/csv; charset=utf-8");
    MHD_add_response_header(r, "Content-Disposition", disp);
    MHD_add_response_header(r, "Cache-Control", "no-store");
    http_add_common_headers(r);
    enum MHD_Result ret = MHD_queue_response(req->conn, 200, r);
    MHD_destroy_response(r);
    return ret;
}
