<scene version="3.0.0">
    <emitter type="constant">
        <rgb name="radiance" value="1e39"/>
    </emitter>
</scene>
