int patch_job_placeholder = 0;
